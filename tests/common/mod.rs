//! Shared helpers of the integration tests.
#![allow(dead_code)]

pub mod browser;
pub mod parallel;
pub mod pass;
