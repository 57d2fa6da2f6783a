"""riga.training."""
