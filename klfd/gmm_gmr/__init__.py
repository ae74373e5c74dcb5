"""The GMM+GMR baseline of the paper's comparison (§6; Calinon et al. 2007).

- :mod:`.gmm_gmr`: time alignment of the demonstrations, the mixture on
  (time, state) and Gaussian mixture regression (``klfd.GMMGMR``);
- :mod:`.gaussian_mixture`: full-covariance Gaussian mixtures fitted by EM;
- :mod:`.gmm_gmr_format`: the baseline's options and its versioned model file.
"""
