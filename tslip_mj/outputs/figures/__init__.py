"""The paper's figures (Figs. 3-10) redrawn from a study folder's saved data alone, no simulation."""

from .figures import FIGURES_DIR, make_figures

__all__ = ["FIGURES_DIR", "make_figures"]
