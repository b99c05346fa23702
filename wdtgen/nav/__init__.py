"""nav stage."""
