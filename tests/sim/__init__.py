"""Tests of the vineyard simulator (vinenav.sim, vinenav simulate)."""
