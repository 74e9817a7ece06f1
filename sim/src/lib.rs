//! placeholder
pub mod fmi;
