"""``afsmc bench``: speed of the compiled closed loop against what users would otherwise run.

Not part of the library's API. The hand-written reference loop and the scikit-fuzzy unit in
this package are deliberately separate implementations: they are the baselines.
"""
