"""The `tslip` command: one module per sub-command; `main` parses and dispatches."""

from .main import build_parser, main

__all__ = ["build_parser", "main"]
