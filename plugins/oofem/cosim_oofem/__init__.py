"""OOFEM as the FEM participant of the FEM–DEM co-simulation (PROTOCOL.md, version 1)."""
