"""riga.viz."""
