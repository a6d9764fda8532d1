"""The live view: core, command line, graph."""
