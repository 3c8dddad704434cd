"""C code generation from the CasADi controller (not yet implemented; see issue 5)."""
