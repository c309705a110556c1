"""File-level helpers every stage shares: safe outputs and the springs file (docs/formats.md).

In: paths and already-computed results. Out: files on disk, written atomically. No physics here.
"""
