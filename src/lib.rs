#![doc = include_str!("../README.md")]
#![warn(missing_docs)]
#![deny(clippy::float_cmp)]

pub mod calibrate;
pub mod dynamics;
pub mod environment;
pub mod frames;
pub mod geomag;
pub mod io;
pub mod orbit;
pub mod sensors;
pub mod simulate;
pub mod spacecraft;
pub mod sun;
pub mod time;
