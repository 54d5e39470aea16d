//! Light shows: formations from shapes, images and point files, the optimal drone-to-target
//! assignment, collision-aware transitions, light programs and the safety report.

pub mod assign;
