#![doc = include_str!("../README.md")]
#![forbid(unsafe_code)]

pub mod attitude;
pub mod bundled;
pub mod calibrate;
pub mod campaign;
pub mod constants;
pub mod damping;
pub mod design;
pub mod dynamics;
pub mod environment;
pub mod frames;
pub mod geomag;
pub mod io;
pub mod limits;
pub mod orbit;
pub mod pipeline;
pub mod report;
pub mod sensors;
pub mod simulate;
pub mod spacecraft;
pub mod sun;
pub mod time;
pub mod validate;
