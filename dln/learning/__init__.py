"""Learned navigation: features, networks, dataset, training, export and the deep controller."""
