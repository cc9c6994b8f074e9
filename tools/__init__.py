"""Developer tools (not part of the library API, not run by the test suite)."""
