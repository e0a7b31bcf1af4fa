"""Gaussian-process surrogates of the time-domain objectives (scikit-learn conventions)."""
