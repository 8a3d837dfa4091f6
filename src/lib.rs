//! The library part of the `sarnet` package: pipelines that use both
//! crates (the renderer's dataset builder and the trainer) and so belong
//! to neither. The command line (`src/commands/`) only parses options and
//! calls these or the two crates.

pub mod demo;
