//! Numeric kernels (in progress)
