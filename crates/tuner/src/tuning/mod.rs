//! Covariance tuning: by the estimation error ([`lambda`], the paper's section 3.2) and
//! by autocovariance least squares ([`als`]).

pub mod als;
pub mod lambda;
pub mod noise;

pub use noise::{NoiseModel, Parameterisation};
