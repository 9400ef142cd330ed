"""``mrcontrol gain DESIGN.toml``: the frequency-domain benchmark of the nonlinear closed loop."""

from __future__ import annotations

from . import add_design_option, print_json
from .progress import PROGRESS_AFTER, Progress, add_quiet_option
from .sweep import check_output

#: the default band, START:STOP:COUNT in Hz: mrcontrol.frequency.DEFAULT_FREQUENCIES (written here too so that
#: building the parser imports nothing heavy; tests/test_frequency.py checks that the two agree)
DEFAULT_FREQUENCIES = "0.5:20:30"

__all__ = ["DEFAULT_FREQUENCIES", "add_parser", "format_gains", "run"]


def add_parser(subparsers) -> None:
    parser = subparsers.add_parser(
        "gain", help="steady-state gains of every design against a sine road's frequency",
        description="Drive each design of a design file with a sine road at each frequency (velocity amplitude "
                    "0.1 m/s, at most 0.05 m; every wheel delayed by its distance over the scenario's speed) and "
                    "give each scored signal's rms over the road's rms once settled, and the band-integrated "
                    "comfort and road-holding indices relative to the baseline (docs/controllers.md).")
    parser.add_argument("design", help="design file (TOML)")
    parser.add_argument("--scenario", metavar="NAME", help="the scenario whose vehicle and speed are used "
                                                           "(default: the first)")
    parser.add_argument("--frequencies", metavar="START:STOP:COUNT", default=DEFAULT_FREQUENCIES,
                        help=f"COUNT log-spaced frequencies from START to STOP, Hz (default {DEFAULT_FREQUENCIES})")
    parser.add_argument("--plot", metavar="FILE.png", help="draw the gains, log-log, one line per design")
    parser.add_argument("--json", action="store_true", help="print JSON")
    add_design_option(parser)
    add_quiet_option(parser)
    parser.set_defaults(run=run)


def format_gains(result: dict) -> str:
    """The band indices, then each signal's gain per frequency, as text."""
    lines = [f"{'design':<16} {'comfort':>9} {'road_holding':>13}   (band indices, ratio to the baseline)"]
    for entry in result["designs"]:
        values = [entry["indices"].get(k) for k in ("comfort", "road_holding")]
        lines.append(f"{entry['name']:<16} " + " ".join(f"{'-' if v is None else format(v, '.3f'):>{w}}"
                                                        for v, w in zip(values, (9, 13))))
    for signal in result["designs"][0]["gain"]:
        lines += ["", f"gain of {signal} (rms / road rms)",
                  f"{'Hz':>8} " + " ".join(f"{e['name'][:12]:>12}" for e in result["designs"])]
        for i, frequency in enumerate(result["frequencies_hz"]):
            lines.append(f"{frequency:>8.3g} " + " ".join(f"{e['gain'][signal][i]:>12.4g}" for e in result["designs"]))
    return "\n".join(lines)


def run(args) -> int:
    from ..frequency import gain_benchmark, parse_frequencies, plot_gains
    from ..study import RunOptions, load_study, pick_designs

    if args.plot:
        check_output("--plot", args.plot, figure=True)   # before anything runs
    study = pick_designs(load_study(args.design), args.designs)
    frequencies = parse_frequencies(args.frequencies)
    progress = Progress(0, label="gain", unit="runs", quiet=args.quiet, after=PROGRESS_AFTER)
    result = gain_benchmark(study, args.scenario, frequencies, RunOptions(progress=progress))
    if args.plot:
        plot_gains(result, args.plot, bound=next(iter(study.bounds()), None), title=study.meta.name)
    if args.json:
        print_json(result)
    else:
        print(format_gains(result))
    return 0
