"""The validation report (``validation``) with its modes and vibration sections, the
paper's tables (``paper``), requirement tables and Markdown helpers."""
