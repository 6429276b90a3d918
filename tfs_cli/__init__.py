"""The ``tfs`` command line: the composition layer that joins the maths core (:mod:`tfs`) with the humanoid
(:mod:`robots`) and the proofs (:mod:`proofs`). Only this package imports all three; ``tfs`` imports neither."""
