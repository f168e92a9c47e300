"""Constants shared with the Rust core (a test checks they are equal to ``_core``'s), so that
the NumPy reference needs nothing from the compiled extension."""

DENSE_MAX_DIM = 10_000
"""Largest N for which a dense N×N matrix is formed (8·N² bytes: 800 MB)."""

RELATIVE_DEGREE_RTOL = 1e-12
"""C A^(s−1) B counts as zero when |C A^(s−1) B| ≤ RELATIVE_DEGREE_RTOL · ‖C‖ ‖A^(s−1) B‖."""
