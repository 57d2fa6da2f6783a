"""riga.registration."""
