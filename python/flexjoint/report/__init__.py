"""Report sections beyond the paper reproduction (flexjoint reproduce)."""
