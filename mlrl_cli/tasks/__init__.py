"""Task kinds, one folder each (the registry comes next)."""
