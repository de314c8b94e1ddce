"""Tests of vinenav.fusion and the fuse pipeline."""
