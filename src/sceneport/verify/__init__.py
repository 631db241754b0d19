"""Verification: rendering scenes with the installed renderers and comparing the images."""
