//! The core's law registry as data (`_core.laws()`): what the Python dataclasses, the CLI and
//! the sweep files are derived from or tested against. Conversion only.

use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use schoenflies::control::{OptionKind, LAWS};

/// Every registered law, in the registry's order: a dict of `name`, `short` (the CLI's
/// name), `title`, `summary`, `model_based`, `friction` (the default compensation),
/// `gains`, a list of `(name, unit, default or None if required)`, and `options`, a list of
/// `(name, kind, unit, doc)` (`kind`: `text`, `numbers`, `schedule` or `bounds`).
#[pyfunction]
pub fn laws(py: Python<'_>) -> PyResult<Bound<'_, PyList>> {
    let out = PyList::empty(py);
    for s in LAWS {
        let d = PyDict::new(py);
        d.set_item("name", s.name)?;
        d.set_item("short", s.short)?;
        d.set_item("title", s.title)?;
        d.set_item("summary", s.summary)?;
        d.set_item("model_based", s.model_based)?;
        d.set_item("friction", s.friction.name())?;
        let gains: Vec<(&str, &str, Option<f64>)> = s
            .gains
            .iter()
            .map(|g| (g.name, g.unit, g.default))
            .collect();
        d.set_item("gains", gains)?;
        let options: Vec<(&str, &str, &str, &str)> = s
            .options
            .iter()
            .map(|o| {
                let kind = match o.kind {
                    OptionKind::Text => "text",
                    OptionKind::Numbers => "numbers",
                    OptionKind::Schedule => "schedule",
                    OptionKind::Bounds => "bounds",
                };
                (o.name, kind, o.unit, o.doc)
            })
            .collect();
        d.set_item("options", options)?;
        out.append(d)?;
    }
    Ok(out)
}
