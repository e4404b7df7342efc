"""Tests that keep the documentation runnable: the tutorial notebook is executed."""
