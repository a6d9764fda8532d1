"""MCAP bags: writing, reading, analysis of recordings, the recorder node."""
