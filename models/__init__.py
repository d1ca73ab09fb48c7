"""The MJCF files of the TSLIP robot and its scene, installed as `tslip_mj.models` (no Python code)."""
