//! No code: see `tests/` for the workspace architecture checks.
