"""riga.evaluation."""
