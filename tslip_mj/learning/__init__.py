"""Learning on the batched environments (stable-baselines3): what the policy controls (`residual`), SB3's view of
a Gymnasium vector env (`sb3`), the side-by-side evaluation (`evaluate`), the training run (`train`) and its
figure (`figure`). Needs the ``rl`` extra (stable-baselines3); what is learned and why: `residual`."""
