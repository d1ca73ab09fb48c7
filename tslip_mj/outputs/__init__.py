"""What the package writes for people: figures, the claims report, Rerun recordings; all from saved data."""
