"""The `pneu` command line and the workspace build."""
