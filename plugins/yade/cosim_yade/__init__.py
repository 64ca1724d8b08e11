"""YADE 2023.02a in the DEM seat of a coupled run, on cosim_kit (plugins/python)."""
