//! The world a flight meets (DESIGN §9): wind (mean, gusts, Dryden turbulence), position
//! error (Gauss-Markov per drone plus a common part), drone failures and link drops, with
//! counter-based randomness identical on the CPU and the GPU backends.

pub mod hash;
pub mod wind;
