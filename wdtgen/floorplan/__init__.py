"""floorplan stage."""
