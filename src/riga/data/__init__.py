"""riga.data."""
