//! The closed loop as a library: a [`scenario::Scenario`] (from a TOML file or built in code),
//! the assets it names loaded once ([`episode::ScenarioAssets`]), one closed-loop trial
//! ([`episode::run_episode`]: settle, render, model, policy, physics, score), the runner over
//! (policy, model) cells and trials ([`runner`]), paired comparisons ([`compare`]) with
//! their statistics ([`stats`]), and the values a run returns ([`report`]).
//!
//! Use this layer to run graspbed from code; [`crate::report`] writes what it returns.

pub mod bench;
pub mod clutter;
pub mod compare;
pub mod episode;
pub mod report;
pub mod runner;
pub mod scenario;
pub mod stats;
