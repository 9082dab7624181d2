"""Figures, renders and the output files of a pattern."""
