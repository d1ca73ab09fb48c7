"""Rerun recordings of TSLIP gaits (a side channel): see `tslip_mj.outputs.rerun.logger` for the entity paths."""

from .logger import (
    DEFAULT_DECIMATION,
    DEFAULT_STEPS,
    FALLBACK_RRD,
    RerunLogger,
    SinkOptions,
    default_blueprint,
    record_markdown,
    save_blueprint,
    view_results,
)

__all__ = [
    "DEFAULT_DECIMATION",
    "DEFAULT_STEPS",
    "FALLBACK_RRD",
    "RerunLogger",
    "SinkOptions",
    "default_blueprint",
    "record_markdown",
    "save_blueprint",
    "view_results",
]
