"""The figure of a training run, drawn from its evaluation.json only (it can be remade without training)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

COLORS = {"designed": "tab:red", "learned": "tab:blue"}


def plot_evaluation(json_path: Path, png_path: Path) -> None:
    """Three panels: the training episodes' returns against env steps; the level-ground returns and apex-speed
    errors of both policies on the same seeds; the rough-ground survivals and the steps each episode reached."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = json.loads(Path(json_path).read_text())
    ev, summ = data["evaluation"], data["summary"]
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    ax = axes[0]
    if data["training_curve"]:
        steps, rets, _ = np.array(data["training_curve"]).T
        ax.plot(steps, rets, ".", alpha=0.3, color="tab:gray", label="training episodes")
        k = max(1, len(rets) // 20)
        if len(rets) >= k:
            ax.plot(steps[k - 1 :], np.convolve(rets, np.ones(k) / k, mode="valid"), "-", label=f"running mean ({k})")
    for name in ("designed", "learned"):
        ax.axhline(ev["level"][name]["mean_return"], color=COLORS[name], ls="--", label=f"{name}, level (eval)")
    ax.set_xlabel("env steps (apex to apex)")
    ax.set_ylabel("episode return")
    ax.set_title(f"PPO, {data['train_env_steps']} steps in {data['train_seconds']:.0f} s")
    ax.legend(fontsize=7)

    ax = axes[1]
    for name in ("designed", "learned"):
        lv = ev["level"][name]
        ax.plot(lv["returns"], "o-", color=COLORS[name], ms=3, label=f"{name}: RMS {lv['speed_error_rms_m_s']:.4f} m/s")
    ratio = summ["return_ratio_level"]
    ax.set_title(f"level ground: return ratio learned/designed {ratio:.3f}")
    ax.set_xlabel("evaluation episode (same seeds)")
    ax.set_ylabel("return")
    ax.legend(fontsize=7, title="apex-speed error", title_fontsize=7)

    ax = axes[2]
    episodes = ev["rough"]["designed"]["episodes"]
    for name, offset in (("designed", -0.2), ("learned", 0.2)):
        st = np.array(ev["rough"][name]["steps"])
        ax.plot(
            np.arange(st.size) + offset,
            st,
            "|",
            color=COLORS[name],
            ms=6,
            label=f"{name}: survived {summ['survived_rough'][name]}",
        )
    ax.set_ylim(0, data["config"]["episode_steps"] * 1.05)
    ax.set_xlabel(f"rough-ground episode ({episodes}, same seeds and terrains)")
    ax.set_ylabel("steps reached")
    ax.set_title(f"random ground steps up to +-{100 * data['config']['eval_max_step']:.0f} cm")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(png_path, dpi=110)
    plt.close(fig)
