"""The hierarchical semantic navigation policy (supplementary S1) and its map-and-plan low level."""
