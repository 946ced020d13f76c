"""``truckcool optimum``: the whole-cycle optimum of one run, replayed like ``simulate``."""

from __future__ import annotations

from pathlib import Path

import click

from truckcool.cli.options import cycles_dir_option
from truckcool.cli.outputs import no_html_option, overwrite_option
from truckcool.cli.simulate_cmd import simulate


@click.command("optimum", short_help="The whole-cycle optimum: the best any controller could do.")
@click.option("--cycle", default="selv-like", show_default=True,
              help="Named cycle (selv-like, vecto-long-haul, vecto-regional-delivery, "
                   "vecto-urban-delivery) or a cycle file.")
@click.option("--ambient", "ambient_c", type=float, default=40.0, show_default=True,
              help="Ambient temperature, degC.")
@click.option("--config", "config", type=click.Path(dir_okay=False, path_type=Path),
              help="Run configuration TOML: [nmpc] sets the problem (weights, reference, "
                   "T_s, rate limits), [optimum] how it is solved (warm start, tolerance).")
@click.option("--out", "out", type=click.Path(file_okay=False, path_type=Path),
              help="Output folder [default: out/<cycle>-<ambient>C-optimum].")
@click.option("--duration", "duration_s", type=float,
              help="Only the first seconds of the cycle.")
@cycles_dir_option
@click.option("--json", "as_json", is_flag=True, help="Print the summary JSON on stdout.")
@overwrite_option
@no_html_option
@click.pass_context
def optimum(ctx, cycle, ambient_c, config, out, duration_s, cycles_dir, as_json, overwrite,
            no_html):
    """The best any controller could do: the whole-cycle optimum with the cycle known.

    Solves the NMPC's problem (same cost, weights, bounds, rate limits and 10 s held moves)
    over the whole cycle at once with IPOPT on the plant's own model, then replays the moves
    through the simulator: the files and summary are those of ``truckcool simulate``, with
    the solver's status, iterations and time (optimum_*). A solve that does not converge is
    an error (exit status 1), never a result.
    """
    from truckcool.control.nmpc.solvers import SolveError

    try:
        ctx.invoke(simulate, cycle=cycle, ambient_c=ambient_c, controller="optimum",
                   config=config, out=out, duration_s=duration_s, cycles_dir=cycles_dir,
                   as_json=as_json, estimator="none", sensor_noise_k=None, seed=0,
                   forecast_kind=None, forecast_error=None, overwrite=overwrite,
                   no_html=no_html, force=False)
    except SolveError as err:
        raise click.ClickException(str(err)) from None
