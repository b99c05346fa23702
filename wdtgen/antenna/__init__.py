"""antenna stage."""
