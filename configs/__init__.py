"""Scene files shipped with loopdem (YAML)."""
