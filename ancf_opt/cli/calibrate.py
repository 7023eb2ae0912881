"""`ancf-opt calibrate SCENE`: fit a scene's [calibration] parameters to its recorded
rows and write the result set (docs/calibration.md)."""
from __future__ import annotations

import argparse
from pathlib import Path

from .paths import out_folder


def run_calibrate(args: argparse.Namespace) -> int:
    """The command. Exit 0 when the fit ended by its tolerances, 1 when it stopped at its
    evaluation limit or a row did not solve at the fitted values."""
    from ..calibration.read import load_calibration
    from ..calibration.report import FILES, STAGES
    from ..calibration.run import run_calibration, write_calibration
    from ..output.files import ResultFolder
    from ..core.errors import BadInput
    if args.workers < 1:
        raise BadInput(f"--workers: must be >= 1, got {args.workers}")
    calibration = load_calibration(args.scene)
    out = out_folder(args.out, Path("results") / calibration.scene.name)
    with ResultFolder(out, FILES) as folder:
        print(f"{calibration.scene.name}: {calibration.scene.n_elements} elements, "
              f"{len(calibration.parameters)} parameters", flush=True)
        run = run_calibration(calibration, lambda line: print(f"  {line}", flush=True),
                              workers=args.workers)
        for parameter in run.document["parameters"]:
            error = parameter["standard_error"]
            print(f"  {parameter['name']}: {parameter['start']:.6g} -> "
                  f"{parameter['value']:.6g} {parameter['unit']}"
                  + (f" +- {error:.2g}" if error is not None else " (not identifiable)")
                  + (" (at a bound)" if parameter["at_bound"] else ""))
        for name, split in run.document["splits"].items():
            stages = [w for w in STAGES if w in split]
            print(f"  {name}: {split['rows']} rows, marker RMSE "
                  + " -> ".join(f"{split[w]['rmse_mm']:.2f}" for w in stages)
                  + " mm, median " + " -> ".join(f"{split[w]['median_mm']:.2f}" for w in stages)
                  + f" mm ({', '.join(stages)})")
            repeats = split["repeats"]
            if repeats["pairs"]:
                print(f"  {name}: {repeats['pairs']} rows repeat another pattern's command "
                      f"(within 1 %): no model without memory gets below "
                      f"{repeats['floor_rms_mm']:.2f} mm RMS on them (fitted "
                      f"{repeats['fitted_rmse_mm']:.2f} mm)")
        if run.document["unidentifiable"]:
            print("  not identifiable from these rows: "
                  + ", ".join(run.document["unidentifiable"]))
        write_calibration(run, calibration, folder.path, figures=not args.no_plot)
        folder.commit()
    print("wrote " + ", ".join(str(out / p.name) for p in sorted(out.iterdir())))
    unsolved = any(s["unsolved_rows"] for s in run.document["splits"].values())
    return 0 if run.fit.success and not unsolved else 1
