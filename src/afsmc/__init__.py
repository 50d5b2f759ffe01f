"""afsmc: depth control of underactuated AUVs around the AFSMC of Chen et al. (2019).

Layers (imports point one way, down this list):
params, models -> design, fuzzy -> control -> sim -> analysis -> cli.
"""
__version__ = "0.1.0"
