"""riga.model."""
