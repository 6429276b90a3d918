"""The composition layer: the ``tfs`` command line, the demo and the report.

It joins the maths core (the rest of :mod:`tfs`) with the humanoid (:mod:`robots`) and the proofs (:mod:`proofs`).
Only this subpackage imports all three; nothing outside it imports it, and ``import tfs`` does not load it.
"""
