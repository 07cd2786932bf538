//! Integration tests live beside this file; see the `[[test]]` entries in Cargo.toml.
//! The README is included here so that its code example is compiled and run as a doc test.
#![doc = include_str!("../README.md")]
