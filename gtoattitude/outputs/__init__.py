"""Presentation: plots, text reports and the firing decision sheet (the files they read are in ``store/``)."""
