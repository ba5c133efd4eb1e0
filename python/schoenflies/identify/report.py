"""The identification report: the robot file, the parameter table, the fit and prediction
figures and the payoff table, written to a directory (``schoenflies identify``)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from .._files import OutputDir
from .estimation import IdentificationResult, TorquePrediction
from .parameters import description
from .payoff import PayoffTable

__all__ = ["write_report"]


def write_report(
    result: IdentificationResult,
    out: str | Path,
    *,
    prediction: TorquePrediction | None = None,
    payoff: PayoffTable | None = None,
) -> list[Path]:
    """Write ``robot.toml`` (if the parameterisation has a robot file), ``parameters.json``,
    ``fit.png``/``.svg``, ``prediction.png``/``.svg`` (if given) and ``report.md``; return the
    paths."""
    d = OutputDir(out)  # never writes through a link; records what it replaces
    if result.parameterisation.limbs == "shared":
        d.text("robot.toml", result.robot.to_toml())
    par = result.parameterisation
    doc: dict[str, Any] = {
        "parameters": {
            n: {"value": v, "unit": u, "what": description(n)}
            for n, u, v in zip(par.names, par.units, result.values.tolist(), strict=True)
        },
        "base_parameters": [
            {
                "name": n,
                "estimate": float(b),
                "std": float(s),
                "std_percent": float(p),
                "prior": float(b0),
            }
            for n, b, s, p, b0 in zip(
                result.base.base_names,
                result.beta,
                result.beta_std,
                result.relative_std,
                result.beta_prior,
                strict=True,
            )
        ],
        "held_at_prior": list(result.held),
        "identifiable": list(result.identifiable),
        "not_identified": dict(result.not_identified),
        "excitation_percent": (
            None if result.excitation is None else (100.0 * result.excitation).tolist()
        ),
        "at_bound": list(result.at_bound),
        "fit_rms_Nm": result.fit.rms.tolist(),
        "options": {k: (list(v) if isinstance(v, tuple) else v) for k, v in result.options.items()},
    }
    if prediction is not None:
        doc["prediction_rms_Nm"] = prediction.rms.tolist()
    d.text("parameters.json", json.dumps(doc, indent=2) + "\n")
    figs = {"fit": result.plot()}
    if prediction is not None:
        figs["prediction"] = prediction.plot(f"Prediction - {prediction.source}")
    for name, fig in figs.items():
        for ext in ("png", "svg"):
            d.figure(f"{name}.{ext}", fig, dpi=130)
    m, s = result.payload
    lines = [
        "# Identification report",
        "",
        f"Log: `{result.fit.source}`; {result.options['samples']} samples at "
        f"{result.options['rate']:g} Hz; position filter cut-off "
        f"{result.options['cutoff']} Hz; {result.options['limbs']} limbs; distal links "
        f"`{result.options['distal']}`.",
        "",
        "## Base parameters",
        "",
        "```",
        result.base.describe(),
        "```",
        "",
        "```",
        result.table(),
        "```",
        "",
        result.identifiability().splitlines()[0].capitalize() + ".",
        *(
            ["", "Not identified by this log (kept at the prior robot's values):", ""]
            + [f"- `{n}`: {why}" for n, why in result.not_identified.items()]
            if result.not_identified
            else []
        ),
        "",
        f"Payload: {m:.4f} kg" + (f" +- {s:.2g} kg (1 sigma)." if s is not None else "."),
        "",
        "## Torque",
        "",
        "RMS residual on the identification data [N m]: "
        + ", ".join(f"joint {i + 1} {v:.4g}" for i, v in enumerate(result.fit.rms))
        + ". Figure: `fit.png`.",
    ]
    if prediction is not None:
        lines += [
            "",
            f"Prediction on `{prediction.source}` [N m]: "
            + ", ".join(f"joint {i + 1} {v:.4g}" for i, v in enumerate(prediction.rms))
            + ". Figure: `prediction.png`.",
        ]
    if payoff is not None:
        lines += [
            "",
            "## Payoff: computed torque with the identified model",
            "",
            payoff.setting + ".",
            "",
            payoff.markdown(),
        ]
    if result.notes:
        lines += ["", "## Notes", ""] + [f"- {n}" for n in result.notes]
    if result.parameterisation.limbs == "shared":
        lines += ["", "The identified robot: `robot.toml`."]
    d.text("report.md", "\n".join(lines) + "\n")
    return d.written
