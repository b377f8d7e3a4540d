"""metrology package."""
