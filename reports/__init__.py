"""PDF stability reports (not yet implemented; see issue 6)."""
