"""pirl stage."""
