"""Thin Gymnasium / PettingZoo classes over the worlds; each class docstring is its page."""
