"""tubedem: piston-driven compaction of granular beds in walled tubes (LIGGGHTS DEM) against continuum theory."""
__version__ = "0.1.0"
