//! `schoenflies._core.PayloadSchedule`: the core's `PayloadSchedule` (conversion only; every
//! check is the core's, its errors `ParameterError`s with keys `payload_schedule.*`).

use numpy::ndarray::Array1;
use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;

use crate::errors::to_pyerr;

/// The end effector's payload [kg] over one period, repeated (see `_core.pyi`).
#[pyclass(module = "schoenflies._core", frozen)]
#[derive(Clone, Copy)]
pub struct PayloadSchedule {
    pub(crate) inner: schoenflies::PayloadSchedule,
}

#[pymethods]
impl PayloadSchedule {
    /// See `_core.pyi`.
    #[new]
    fn new(period: f64, breakpoints: Vec<(f64, f64)>) -> PyResult<Self> {
        Ok(PayloadSchedule {
            inner: schoenflies::PayloadSchedule::new(period, &breakpoints).map_err(to_pyerr)?,
        })
    }

    /// See `_core.pyi`.
    #[staticmethod]
    fn pick_and_place(period: f64, pick: f64, place: f64, mass: f64) -> PyResult<Self> {
        Ok(PayloadSchedule {
            inner: schoenflies::PayloadSchedule::pick_and_place(period, pick, place, mass)
                .map_err(to_pyerr)?,
        })
    }

    /// The period [s].
    #[getter]
    fn period(&self) -> f64 {
        self.inner.period()
    }

    /// The breakpoints `[(t [s], mass [kg]), ...]`, in order.
    #[getter]
    fn breakpoints(&self) -> Vec<(f64, f64)> {
        self.inner.breakpoints().collect()
    }

    /// The payload [kg] at each time of `t` [s] (the schedule repeats).
    fn mass_at<'py>(
        &self,
        py: Python<'py>,
        t: PyReadonlyArray1<'py, f64>,
    ) -> Bound<'py, PyArray1<f64>> {
        let out: Array1<f64> = t.as_array().mapv(|x| self.inner.mass_at(x));
        out.into_pyarray(py)
    }

    /// The largest scheduled payload [kg].
    #[getter]
    fn max_mass(&self) -> f64 {
        self.inner.max_mass()
    }

    /// The time-average payload [kg] over one period.
    #[getter]
    fn mean_mass(&self) -> f64 {
        self.inner.mean_mass()
    }
}
