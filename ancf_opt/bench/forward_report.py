"""The forward benchmark's report: its tables in markdown and its figure, from the
numbers :func:`.forward.run_forward_benchmark` measured."""
from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from ..model.codegen import NATIVE_FLAGS
from .common import LENGTH, NU, markdown_table, observed_order
from .forward_cases import CONTINUUM_CANDIDATES, PATHS, ELEMENT_LABELS, TIMING_ROUNDS

def refinement_cells(cells: list[dict]) -> list:
    """A refinement row's cells from its records (one per mesh, in order): the errors
    against the rod ('n.c.' where not converged), against the second reference ('-'
    where there is none), and the observed order against the second from 16 elements on
    (only where every one of those meshes converged)."""
    first = [r["tip_error_L"] if r["converged"] else "n.c." for r in cells]
    second = [("-" if r["limit_error_L"] is None else r["limit_error_L"])
              if r["converged"] else "n.c." for r in cells]
    tail = [r for r in cells if r["elements"] >= 16]
    order = observed_order([r["elements"] for r in tail], [r["limit_error_L"] for r in tail]) \
        if len(tail) > 1 and all(r["converged"] and r["limit_error_L"] for r in tail) else "-"
    return [*first, *second, order]


def forward_markdown(report: dict, elements: list[int]) -> str:
    parts = [f"Machine: {report['machine']}; a solve time is the median over "
             f"{TIMING_ROUNDS} rounds, spread over the run, of the median of "
             f"{report['repeats']} solves, after the build and a first solve (its time is "
             "its own column). Produced by `ancf-opt bench forward`.", ""]
    if "cold_compile_s" in report:
        parts += [f"Symbolic build plus compilation of the structural element functions with an "
                  f"empty cache (`gcc {' '.join(NATIVE_FLAGS)}`, called through ctypes): "
                  f"{report['cold_compile_s']:.2f} s; with the cache filled (every later run) "
                  "the `compile s` column applies.", ""]
    parts += ["### Rolling-up, lambda = 1 and 2 (2: the closed circle)", ""]
    parts.append(markdown_table(
        ["lambda", "model", "element", "elements", "compiled", "tip error / L", "Newton it.",
         "load steps", "failed steps", "build s", "compile s", "first solve ms",
         "solve ms (median)", "solve ms (min)"],
        [[r["lambda"], r["model"], ELEMENT_LABELS[r["element"]], r["elements"], r["compiled"],
          r["tip_error_L"], r["newton_iterations"],
          r["load_steps"], r["failed_steps"], r["build_s"], r["compile_s"], r["first_solve_ms"],
          r["solve_ms_median"], r["solve_ms_min"]] for r in report["timing"]]))
    parts += ["", "### Rolling-up tip error / L against element count", ""]
    rows = []
    for model, element in PATHS:
        for lam in (0.5, 1.0, 2.0):
            errs = [r["tip_error_L"] for r in report["accuracy"]
                    if (r["model"], r["element"], r["lambda"]) == (model, element, lam)]
            mid = [e for n, e in zip(elements, errs) if 8 <= n <= 32]
            order = observed_order([n for n in elements if 8 <= n <= 32], mid) if len(mid) > 1 else np.nan
            rows.append([model, ELEMENT_LABELS[element], lam, *errs, order])
    parts.append(markdown_table(["model", "element", "lambda", *[f"{n} el." for n in elements],
                            "order (8-32)"], rows))
    parts += ["", "### Continuum model under refinement: tip error / L against the rod's arc "
              "and against the element's own limit", "",
              "The limit is the director rod (`validation/references.py`, "
              "`director_rod_arc_tip`): plane sections with uniform transverse stretch, the "
              "element's axial strain measure and the split's transverse elasticity; "
              "'-' where the remedy has no such limit. 'n.c.': not converged. Order: "
              "observed, against the limit, from 16 to 64 elements ('-' if one of them "
              "did not converge).", ""]
    meshes = sorted({r["elements"] for r in report["remedies"]})
    rows = []
    for remedy, frame, points in CONTINUUM_CANDIDATES:
        for lam in (0.5, 1.0, 2.0):
            cells = [r for r in report["remedies"]
                     if (r["remedy"], r["moment_frame"], r["in_plane_points"], r["lambda"])
                     == (remedy, frame, points, lam)]
            rows.append([remedy, frame, "axial" if points is None else points, lam,
                         *refinement_cells(cells)])
    parts.append(markdown_table(
        ["locking remedy", "moment frame", "in-plane points", "lambda",
         *[f"arc, {n} el." for n in meshes],
         *[f"limit, {n} el." for n in meshes], "order (limit)"], rows))
    parts += ["", "### The continuum element (fibre_stretch, section frame) across Poisson's "
              "ratios and on a tube", "",
              "'rod': rolling-up (lambda) against the exact arc, tip force (alpha = F L^2 / "
              "EI) against the extensible elastica. 'nearest': rolling-up against the "
              "element's limit (the director rod of that section and ratio), tip force "
              "against the shearable (Reissner) elastica with GA (the element's directors "
              "shear uniformly over the section); no closed-form limit of this element is "
              "known for a force, whose section also narrows with the curvature. Order: "
              "observed against 'nearest' from 16 to 64 elements.", ""]
    rows = []
    sections = report.get("continuum_sections", [])
    meshes = sorted({r["elements"] for r in sections})
    keys = list(dict.fromkeys((r["section"], r["poissons_ratio"], r["load"], r["value"])
                              for r in sections))
    for section, nu, load, value in keys:
        cells = [r for r in sections if (r["section"], r["poissons_ratio"], r["load"],
                                         r["value"]) == (section, nu, load, value)]
        rows.append([section, nu, ("lambda = " if load == "moment" else "alpha = ") + f"{value:g}",
                     *refinement_cells(cells)])
    parts.append(markdown_table(
        ["section", "nu", "case", *[f"rod, {n} el." for n in meshes],
         *[f"nearest, {n} el." for n in meshes], "order"], rows))
    parts += ["", "### Slender sections: the in-plane rule of the continuum element", "",
              f"Rolling-up, solid sections, L = {LENGTH:g} m, nu = {NU:g}, the default "
              "element (fibre_stretch, section frame) with the section's in-plane strains "
              "on 2 Gauss points (the default) or on the full 5-point rule. 'arc': against "
              "the exact arc; 'limit': against the director rod; 'limit vs arc': the two "
              "references' distance (closed form), the part of the error that is the "
              "continuum's material and section stretch, O((k R)^2). Order against the "
              "limit from 16 to 64 elements.", ""]
    slender = report.get("slender", [])
    meshes = sorted({r["elements"] for r in slender})
    rows = []
    for key in dict.fromkeys((r["diameter_m"], r["in_plane_points"], r["lambda"])
                             for r in slender):
        cells = [r for r in slender
                 if (r["diameter_m"], r["in_plane_points"], r["lambda"]) == key]
        rows.append([f"{1e3 * key[0]:g}", key[1], key[2], *refinement_cells(cells),
                     cells[0]["limit_vs_arc_L"]])
    parts.append(markdown_table(
        ["D mm", "in-plane points", "lambda", *[f"arc, {n} el." for n in meshes],
         *[f"limit, {n} el." for n in meshes], "order (limit)", "limit vs arc"], rows))
    parts += ["", "### Inner Newton iteration, structural, 16 elements, lambda = 2 (VM)", ""]
    base = report["methods"][0]["solve_ms_median"]
    parts.append(markdown_table(["method", "Newton it.", "load steps", "failed steps",
                            "solve ms (median)", "time / mip"],
                           [[r["method"], r["newton_iterations"], r["load_steps"],
                             r["failed_steps"], r["solve_ms_median"],
                             r["solve_ms_median"] / base] for r in report["methods"]]))
    parts += ["", "### Other exact references (structural model)", ""]
    rows = [[r["case"], r["elements"], r["error_vs_extensible_elastica_L"],
             r["error_vs_inextensible_elastica_L"]] for r in report["validation"]]
    parts.append(markdown_table(["case", "elements", "vs extensible elastica / L",
                            "vs inextensible elastica / L"], rows))
    parts += ["", "### Stepped robot (Section 6.2): tip error / L against the chain of arcs, "
              "outer-surface axial strain", "",
              "Paper, lambda = 1/2: ANCF -0.0908 .. +0.0901, ANSYS -0.08877 .. +0.08596. "
              "'exact' is the chain of arcs' outer fibre, +-k R + (k R)^2 / 2. 'director-rod "
              "chain': the continuum element's limit (a director-rod arc per segment, "
              "`stepped_robot_director_rod_tip`).", ""]
    parts.append(markdown_table(
        ["I_ave", "model", "elements", "lambda", "M [N m]", "tip error / L",
         "vs director-rod chain / L", "strain min", "strain max", "exact min", "exact max"],
        [[r["average_second_moment"], r["model"], r["elements"], r["lambda"], r["moment_Nm"],
          r["tip_error_L"] if r["converged"] else "not converged",
          "-" if r.get("director_rod_error_L") is None else r["director_rod_error_L"],
          r["strain_min"], r["strain_max"], r["exact_strain_min"], r["exact_strain_max"]]
         for r in report["stepped"]]))
    parts += ["", "### Element tangent, one mapped call over 16 elements", ""]
    structural = report["element_tangent"][0]["compiled_ms"]
    parts.append(markdown_table(["model", "SX instructions per element", "VM ms", "gcc flags",
                                 "compiled ms", "compiled / structural compiled",
                                 "compile s (empty cache)"],
                                [[r["model"], r["instructions"], r["vm_ms"], r["flags"],
                                  r["compiled_ms"], r["compiled_ms"] / structural, r["compile_s"]]
                                 for r in report["element_tangent"]]))
    parts += ["", "### Where a Newton iteration goes (structural, 16 elements, lambda = 2, "
              "cold from the straight robot)", "",
              f"Medians over {TIMING_ROUNDS} rounds (each: a first solve, then "
              f"{report['repeats']} timed ones and the parts timed alone); the range is "
              "that of the rounds' time per iteration.", ""]
    parts.append(markdown_table(
        ["element", "out-of-plane coordinates", "free", "half-bandwidth", "solve ms",
         "Newton it.", "load steps", "failed steps", "us per iteration", "range us",
         "element loop us", "rest of assembly us", "banded LU + solve us", "stresses us",
         "loop us"],
        [[r["element"], "none" if r["element"] == "planar" else
          "fixed" if r["planar"] else "free", r["free_coordinates"], r["half_bandwidth"],
          r["solve_ms"], r["newton_iterations"], r["load_steps"], r["failed_steps"],
          r["iteration_us"], "%.0f-%.0f" % tuple(r["iteration_us_range"]), r["kernel_us"],
          r["assembly_us"], r["solve_us"], r["stresses_us"], r["loop_us"]]
         for r in report["iteration"]]))
    parts += ["", "### Exudyn's ANCFCable2D on the same problem (same run)", ""]
    if "exudyn" not in report:
        parts.append("Exudyn is not installed (`pip install -e \".[compare]\"`); not compared.")
    else:
        rows = []
        for r in report["exudyn"]:
            row = [r["elements"], r["tip_error_L"], r["solve_ms"]]
            for element in ("planar", "spatial"):
                mine = next(t for t in closed_circle(report) if t["model"] == "structural"
                            and t["element"] == element and t["elements"] == r["elements"])
                row += [mine["tip_error_L"], mine["solve_ms_median"],
                        mine["solve_ms_median"] / r["solve_ms"],
                        time_at_error(closed_circle(report), element, r["tip_error_L"])
                        / r["solve_ms"]]
            rows.append(row)
        parts += ["Cold closed circle (lambda = 2); Exudyn 1 load step, Newton to relative "
                  "tolerance 1e-10, EigenSparse; ancf-opt the structural model on the planar "
                  "element and on the 3D element (out-of-plane coordinates fixed), compiled. "
                  "Medians; a ratio is ancf-opt's time over Exudyn's, at equal elements and "
                  "at Exudyn's error (interpolated along ancf-opt's error-time curve).", ""]
        parts.append(markdown_table(
            ["elements", "Exudyn tip error / L", "Exudyn ms",
             "planar: tip error / L", "planar ms", "planar ratio, equal elements",
             "planar ratio, equal error", "3D: tip error / L", "3D ms",
             "3D ratio, equal elements", "3D ratio, equal error"], rows))
    return "\n".join(parts) + "\n"


def closed_circle(report: dict) -> list[dict]:
    """The timed rows of lambda = 2 (what Exudyn is compared on and the figure shows)."""
    return [r for r in report["timing"] if r["lambda"] == 2.0]


def time_at_error(timing: list[dict], element: str, error: float | None) -> float:
    """ancf-opt's structural solve time [ms] on ``element`` at ``error`` (log-log
    interpolation over its meshes; nan outside the errors it reached)."""
    rows = sorted((r for r in timing if r["model"] == "structural" and r["element"] == element
                   and r["converged"]),
                  key=lambda r: -r["tip_error_L"])
    if error is None or not rows:
        return float("nan")
    log_e = np.log([r["tip_error_L"] for r in rows])
    log_t = np.log([r["solve_ms_median"] for r in rows])
    # Outside ancf-opt's range of errors there is nothing to interpolate: nan, not a clamp.
    return float(np.exp(np.interp(-np.log(error), -log_e, log_t, left=np.nan,
                                  right=np.nan)))


def plot_error_against_time(report: dict, path: Path) -> None:
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    for (model, element), marker in zip(PATHS, ("o", "^", "s")):
        rows = [r for r in closed_circle(report)
                if (r["model"], r["element"]) == (model, element)]
        ax.loglog([r["solve_ms_median"] for r in rows], [r["tip_error_L"] for r in rows],
                  marker=marker, label=f"{model}, {ELEMENT_LABELS[element]} element "
                                       f"({'compiled' if rows[0]['compiled'] else 'VM'})")
        for r in rows:
            ax.annotate(f"{r['elements']}", (r["solve_ms_median"], r["tip_error_L"]),
                        textcoords="offset points", xytext=(4, 4), fontsize=7)
    ax.set_xlabel("solve time after build [ms] (median)")
    ax.set_ylabel("tip error / L")
    ax.set_title("Rolling-up lambda = 2: error against solve time (labels: elements)",
                 fontsize=9)
    ax.grid(alpha=0.3, which="both")
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
