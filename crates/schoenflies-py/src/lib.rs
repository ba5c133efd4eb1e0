//! Python bindings of the schoenflies core: conversion only (numpy <-> core types,
//! core errors -> `schoenflies.errors` exceptions). No model code lives here.

// Batch functions return tuples of numpy arrays; their types read best spelled out.
#![allow(clippy::type_complexity)]

mod callback;
mod conv;
mod dynamics;
mod errors;
mod identify;
mod laws;
mod model;
mod payload;
mod sim;
mod stability;
mod topp;

use pyo3::prelude::*;

/// Native core of schoenflies (private: use the `schoenflies` package).
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<model::Model>()?;
    m.add_class::<sim::Controller>()?;
    m.add_class::<callback::PyReference>()?;
    m.add_class::<payload::PayloadSchedule>()?;
    m.add_function(wrap_pyfunction!(sim::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(sim::simulate_batch, m)?)?;
    m.add_function(wrap_pyfunction!(stability::stability, m)?)?;
    m.add_function(wrap_pyfunction!(sim::log_metrics, m)?)?;
    m.add_function(wrap_pyfunction!(sim::cycle_window, m)?)?;
    m.add_function(wrap_pyfunction!(model::builtin_params, m)?)?;
    m.add_function(wrap_pyfunction!(model::builtin_robots, m)?)?;
    m.add_function(wrap_pyfunction!(model::schema, m)?)?;
    m.add_function(wrap_pyfunction!(model::renamed_keys, m)?)?;
    m.add_function(wrap_pyfunction!(model::optional_sections, m)?)?;
    m.add_function(wrap_pyfunction!(model::unknown_key_hint, m)?)?;
    m.add_function(wrap_pyfunction!(model::check_drive, m)?)?;
    m.add_function(wrap_pyfunction!(sim::control_laws, m)?)?;
    m.add_function(wrap_pyfunction!(sim::run_options, m)?)?;
    m.add_function(wrap_pyfunction!(laws::laws, m)?)?;
    m.add_function(wrap_pyfunction!(model::arm_pairs, m)?)?;
    m.add_function(wrap_pyfunction!(model::verdicts, m)?)?;
    m.add_function(wrap_pyfunction!(model::all_modes, m)?)?;
    m.add_function(wrap_pyfunction!(dynamics::dynamics_terms, m)?)?;
    m.add_function(wrap_pyfunction!(dynamics::inverse_dynamics, m)?)?;
    m.add_function(wrap_pyfunction!(dynamics::forward_dynamics, m)?)?;
    m.add_function(wrap_pyfunction!(dynamics::energy, m)?)?;
    m.add_function(wrap_pyfunction!(dynamics::friction_torque, m)?)?;
    m.add_function(wrap_pyfunction!(dynamics::torque_profile, m)?)?;
    identify::register(m)?;
    m.add_class::<topp::PathTable>()?;
    m.add_function(wrap_pyfunction!(topp::time_optimal_pieces, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
