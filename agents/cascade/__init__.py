"""Cascade neural networks with variable activation functions, trained by NDEKF or quickprop."""
