"""HTML and PDF reports rendered from saved results."""
