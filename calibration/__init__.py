"""The twin against the real car: fits to measurements (``fit``), recorded runs (``runs``),
overhead videos (``overhead``)."""
