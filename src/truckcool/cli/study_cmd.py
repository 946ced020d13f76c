"""``truckcool compare`` and ``truckcool study {horizons,weights,report}``.

Every command runs its scenarios through :func:`truckcool.studies.run_study` (in-process, local
processes, or a Dask cluster with ``--scheduler``), then rebuilds ``results.csv``,
``tables.md`` and the figures from the per-scenario files in ``--out``. Rerunning the same
command resumes: finished scenarios with unchanged inputs are skipped.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from pathlib import Path

import click
from rich.console import Console

from truckcool.cli.options import cycles_dir_option
from truckcool.cli.outputs import (
    no_html_option,
    overwrite_option,
    prepare_study,
    study_provenance,
    write_html,
)
from truckcool.errors import InputError
from truckcool.report import build_report
from truckcool.studies import (
    PAPER_AMBIENTS_C,
    PAPER_CYCLES,
    TABLE6_CONFIGS,
    ExecutionConfig,
    StudyFiles,
    StudyStore,
    compare_scenarios,
    horizon_scenarios,
    run_study,
    weight_scenarios,
)
from truckcool.studies.definitions import PAPER_CONTROLLERS, STUDY_AMBIENT_C, STUDY_CYCLE
from truckcool.studies.scenario import CONTROLLERS


def _split(values: tuple[str, ...]) -> list[str]:
    """``--x a,b --x c`` -> [a, b, c], order kept, duplicates dropped."""
    items = [v.strip() for raw in values for v in raw.split(",") if v.strip()]
    return list(dict.fromkeys(items))


def _floats(values: tuple[str, ...], option: str) -> list[float]:
    out = []
    for v in _split(values):
        try:
            out.append(float(v))
        except ValueError:
            raise InputError(f"{option} {v!r}: not a number (e.g. {option} 30,35,40)") from None
    return out


def _controllers(values: tuple[str, ...]) -> list[str]:
    names = _split(values)
    bad = [n for n in names if n not in CONTROLLERS]
    if bad:
        raise InputError(f"--controllers {bad[0]!r}: unknown controller; valid: "
                         f"{', '.join(CONTROLLERS)}")
    return names


def _execution_options(fn: Callable) -> Callable:
    """Options shared by every study command: output, files, where and how long to run."""
    opts = [
        click.option("--out", "out", required=True,
                     type=click.Path(file_okay=False, path_type=Path),
                     help="Study directory (created; rerun the same command to resume)."),
        click.option("--duration", "duration_s", type=float,
                     help="Truncate every cycle to its first seconds (smoke runs)."),
        click.option("--jobs", "-j", type=int,
                     help="Local worker processes [default: number of cores]; 1 runs in "
                          "this process."),
        click.option("--scheduler", metavar="ADDRESS",
                     help="Run on a Dask cluster (e.g. tcp://host:8786) instead of locally."),
        click.option("--retries", "retries", type=int, default=2, show_default=True,
                     help="Rerun a scenario whose worker process died (killed, out of memory) "
                          "up to this many times before recording it as failed."),
        click.option("--config", "config", type=click.Path(dir_okay=False, path_type=Path),
                     help="Run configuration TOML ([circuit], [actuators], [nmpc], ...), as "
                          "for `truckcool simulate`; its content is part of each fingerprint."),
        cycles_dir_option,
        click.option("--no-figures", is_flag=True, help="Skip drawing figures."),
        click.option("--no-progress", is_flag=True, help="No progress bar."),
        overwrite_option,
        no_html_option,
    ]
    return functools.reduce(lambda f, o: o(f), reversed(opts), fn)


def _check_kind(out: Path, kind: str) -> None:
    if (out / "study.json").exists():
        existing = StudyStore(out).read_manifest().get("kind")
        if existing != kind:
            raise InputError(f"{out} holds a '{existing}' study; use another --out for "
                             f"'{kind}'")


def _check_cycle_files(scenarios, cycles_dir) -> None:
    """Read every user cycle file once, so a bad or implausible one fails before any run.

    The named cycles are the shipped, checked ones. Studies have no ``--force``: the workers
    run each scenario with the default plausibility checks.
    """
    from truckcool.cycles import CYCLE_NAMES, load_cycle

    for cycle in dict.fromkeys(s.cycle for s in scenarios):
        if cycle not in CYCLE_NAMES:
            load_cycle(cycle, cycles_dir)


def _run(kind: str, scenarios, opts: dict, manifest_extra: dict | None = None) -> None:
    out: Path = opts["out"]
    _check_kind(out, kind)
    if opts["duration_s"] is not None and not opts["duration_s"] >= 2:
        raise InputError(f"--duration {opts['duration_s']:g}: need at least 2 s")
    _check_cycle_files(scenarios, opts["cycles_dir"])
    record = prepare_study(kind, scenarios, opts)
    console = Console(stderr=True)
    with study_provenance(out, record):
        run = run_study(kind, scenarios, out,
                        files=StudyFiles(params_file=opts["config"],
                                         cycles_dir=opts["cycles_dir"]),
                        execution=ExecutionConfig(jobs=opts["jobs"], scheduler=opts["scheduler"],
                                                  retry_crashed=opts["retries"]),
                        progress=not opts["no_progress"], console=console,
                        manifest_extra=manifest_extra)
    files = build_report(out, figures=not opts["no_figures"])
    html = write_html(out, not opts["no_html"])
    click.echo(files.tables_md.read_text())
    where = f" on {run.pool}" if run.pool else ""
    retried = (f", {len(run.retried)} reruns after a worker process died" if run.retried
               else "")
    console.print(f"{kind}: {len(run.computed)} computed{where}, {len(run.skipped)} already "
                  f"done, {len(run.failed)} failed{retried}; wrote {files.results_csv}, "
                  f"{files.tables_md}" + "".join(f", {p}" for p in files.figures)
                  + (f", {html}" if html else ""), soft_wrap=True)
    if run.failed:
        raise click.ClickException(f"{len(run.failed)} of {len(scenarios)} scenarios failed "
                                   f"(errors in {files.results_csv}); rerun to retry them")


@click.command(short_help="The paper's matrix: cycles x ambients x controllers.")
@click.option("--cycles", multiple=True, metavar="NAMES",
              help=f"Cycles, comma-separated [default: {','.join(PAPER_CYCLES)}].")
@click.option("--ambients", multiple=True, metavar="DEGC",
              help="Ambient temperatures, degC [default: 30,35,40].")
@click.option("--controllers", multiple=True, metavar="NAMES",
              help=f"Controllers among {', '.join(CONTROLLERS)} [default: nmpc, pi, rb, the "
                   "paper's, in this order]; with optimum every table gets J and the gap to "
                   "the whole-cycle optimum.")
@_execution_options
def compare(cycles, ambients, controllers, **opts):
    """The paper's comparison matrix: cycles x ambients x controllers (Tables 12-17, Figs. 12-14).

    Writes DIR/results.csv (one row per run), DIR/tables.md and DIR/figures/tcl1_<cycle>.png.
    """
    cycles = _split(cycles) or list(PAPER_CYCLES)
    ambients_c = _floats(ambients, "--ambients") or list(PAPER_AMBIENTS_C)
    ctrls = _controllers(controllers) or list(PAPER_CONTROLLERS)
    scenarios = compare_scenarios(cycles, ambients_c, ctrls, duration_s=opts["duration_s"])
    _run("compare", scenarios, opts,
         {"cycles": cycles, "ambients_c": ambients_c, "controllers": ctrls})


@click.group(short_help="NMPC design studies, robustness, reports.")
def study() -> None:
    """NMPC design studies of the paper (Tables 6 and 7), robustness, and report rebuilding."""


_cycle_option = click.option("--cycle", default=STUDY_CYCLE, show_default=True,
                             help="Cycle of the study.")
_ambient_option = click.option("--ambient", "ambient_c", type=float, default=STUDY_AMBIENT_C,
                               show_default=True, help="Ambient temperature, degC.")


@study.command(short_help="Table 6 / Fig 11: E_CS and wall time per (Ts, p, c).")
@_cycle_option
@_ambient_option
@click.option("--only", "only", multiple=True, metavar="TESTS",
              help="Run only these Table 6 tests, comma-separated (e.g. T1,T3) [default: all].")
@click.option("--optimum/--no-optimum", default=True, show_default=True,
              help="Also solve the whole-cycle optimum: the reference row (J, gap to it).")
@_execution_options
def horizons(cycle, ambient_c, only, optimum, **opts):
    """Table 6 / Fig. 11: the five (Ts, p, c) NMPC configurations; E_CS and wall time."""
    names = _split(only)
    known = [h.test for h in TABLE6_CONFIGS]
    bad = [n for n in names if n not in known]
    if bad:
        raise InputError(f"--only {bad[0]!r}: not a Table 6 test; valid: {', '.join(known)}")
    configs = [h for h in TABLE6_CONFIGS if not names or h.test in names]
    _run("horizons", horizon_scenarios(cycle, ambient_c, configs, duration_s=opts["duration_s"],
                                       optimum=optimum), opts)


@study.command(short_help="Table 7: T_cl1, E_CS, e_CS per (K1, K2).")
@_cycle_option
@_ambient_option
@click.option("--baselines/--no-baselines", default=True, show_default=True,
              help="Also run the PI and RB baselines the paper compares against.")
@_execution_options
def weights(cycle, ambient_c, baselines, **opts):
    """Table 7: the seven (K1, K2) pairs; mean/max T_cl1, E_CS, e_CS, 60 degC violations."""
    _run("weights", weight_scenarios(cycle, ambient_c, duration_s=opts["duration_s"],
                                     baselines=baselines), opts)


@study.command(short_help="Savings at equal temperature: energy-temperature fronts.")
@_cycle_option
@_ambient_option
@click.option("--families", multiple=True, metavar="NAMES",
              help="Controller families among nmpc, optimum, pi, rb [default: all four].")
@_execution_options
def pareto(cycle, ambient_c, families, **opts):
    """Energy against temperature penalty per family: PI setpoint, RB threshold shift, the
    K1/K2 ratio of the NMPC and of the optimum; the NMPC's saving at equal penalty beside the
    paper-style saving. Writes DIR/tables.md and DIR/figures/pareto.png."""
    from truckcool.studies.pareto import FAMILIES, pareto_scenarios

    fams = _split(families) or list(FAMILIES)
    bad = [f for f in fams if f not in FAMILIES]
    if bad:
        raise InputError(f"--families {bad[0]!r}: valid: {', '.join(FAMILIES)}")
    _run("pareto", pareto_scenarios(cycle, ambient_c, families=fams,
                                    duration_s=opts["duration_s"]), opts)


@study.command(short_help="The NMPC's gap to the whole-cycle optimum against compute.")
@click.option("--cycles", multiple=True, metavar="NAMES",
              help=f"Cycles, comma-separated [default: {','.join(PAPER_CYCLES)}].")
@click.option("--ambient", "ambient_c", type=float, default=35.0, show_default=True,
              help="Ambient temperature, degC.")
@_execution_options
def gap(cycles, ambient_c, **opts):
    """The NMPC at several (p, c) and the optimum per cycle: gap of J to the optimum against
    the p50 solve time (table, DIR/figures/gap_vs_compute.png)."""
    from truckcool.studies.pareto import gap_scenarios

    _run("gap", gap_scenarios(_split(cycles) or list(PAPER_CYCLES), ambient_c,
                              duration_s=opts["duration_s"]), opts)


@study.command(short_help="NMPC saving under imperfect forecasts, models and sensors.")
@click.option("--cycles", multiple=True, metavar="NAMES",
              help=f"Cycles, comma-separated [default: {','.join(PAPER_CYCLES)}].")
@click.option("--ambient", "ambient_c", type=float, default=35.0, show_default=True,
              help="Ambient temperature, degC.")
@click.option("--identify-seed", type=int, default=0, show_default=True,
              help="Seed of the virtual bench whose fitted model is one of the conditions.")
@_execution_options
def robustness(cycles, ambient_c, identify_seed, **opts):
    """NMPC vs the paper's PI, the model-tuned PI and RB under forecast errors (noisy 10/30 %,
    route, hold), controller-model errors (the identified model; +-20 % on R_M,oil, R_aux,cl,
    alpha_M,air, the radiator Nusselt coefficients) and the EKF.

    Writes DIR/tables.md (saving vs each baseline, T_cl1 max, seconds above 48 degC per
    condition), DIR/figures/robustness.png and DIR/results.csv; the identified model is fitted
    once into DIR/identified/.
    """
    from truckcool.studies.inputs import resolve_inputs
    from truckcool.studies.robustness import identified_model, robustness_scenarios

    cycles = _split(cycles) or list(PAPER_CYCLES)
    _check_kind(opts["out"], "robustness")
    # refuse a missing cycle or a bad config before the fit's 15 s
    resolve_inputs(StudyFiles(params_file=opts["config"], cycles_dir=opts["cycles_dir"]), cycles)
    with Console(stderr=True).status("fitting the identified model (virtual bench, once)"):
        identified = identified_model(opts["out"], seed=identify_seed)
    _run("robustness", robustness_scenarios(cycles, ambient_c, identified,
                                            duration_s=opts["duration_s"]), opts,
         {"cycles": cycles, "ambients_c": [ambient_c]})


@study.command(short_help="Rebuild tables and figures of a study directory.")
@click.argument("out", type=click.Path(file_okay=False, exists=True, path_type=Path))
@click.option("--no-figures", is_flag=True, help="Skip drawing figures.")
@no_html_option
def report(out, no_figures, no_html):
    """Rebuild results.csv, tables.md, figures and report.html of the study in OUT."""
    files = build_report(out, figures=not no_figures)
    html = write_html(out, not no_html)
    click.echo(files.tables_md.read_text())
    Console(stderr=True).print(f"{files.n_ok} ok, {files.n_failed} failed, {files.n_missing} "
                               f"not run; wrote {files.results_csv}, {files.tables_md}"
                               + "".join(f", {p}" for p in files.figures)
                               + (f", {html}" if html else ""), soft_wrap=True)


def register(cli: click.Group) -> None:
    """Add ``compare`` and ``study`` to the ``truckcool`` group.

    Parameters
    ----------
    cli : click.Group
        The ``truckcool`` group.
    """
    cli.add_command(compare)
    cli.add_command(study)
