//! Trajectory retrieval with dynamic features (Rozo et al. 2016, section
//! 3.2, eq. 12-20; SPEC section 4): given a state sequence, the most likely
//! trajectory and its covariance, in O(T) by banded Cholesky and selected
//! inversion.
