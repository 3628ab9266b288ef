"""Amortised planning: one policy trained across a distribution of scenarios answers a new question in
one forward pass (``python -m uavrl.amortize``; docs/amortized.md)."""
