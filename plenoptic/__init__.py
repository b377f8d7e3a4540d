"""plenoptic package."""
