//! Power-law fitting after Clauset, Shalizi & Newman (2009, SIAM Review 51:661).
//!
//! Continuous and exact discrete maximum-likelihood fits, xmin selection by
//! the Kolmogorov–Smirnov distance, bootstrap goodness of fit, and
//! likelihood-ratio tests against alternative heavy-tailed distributions.
//! Depends on no other crate of this workspace: it works on any data.
