"""The ``pneumadrive`` command line: a thin layer over the library.

Every error caused by input (a bad file, parameter or option) is printed as one line
``pneumadrive: error: ...`` with exit status 2; nothing is written in that case.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .errors import ParameterError, SimulationError


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, no usage block
        raise ParameterError(f"{self.prog}: {message} (see --help)")


def _bench(path: str | None):
    from .params import Bench, default_bench

    return default_bench() if path is None else Bench.from_toml(path)


def _cmd_simulate(args) -> int:
    import numpy as np

    from .plots import plot_drive
    from .simulate import InitialState, simulate

    bench = _bench(args.bench)
    if not args.duration > 0:
        raise ParameterError(f"--duration = {args.duration:g} s: must be > 0")
    out = Path(args.out)
    # open-loop demonstration: a slow push-pull sine from balanced pressures; the
    # carriage breaks away, slips and sticks at every half period
    c = bench.cylinder
    p_p = 4.5e5
    p_n = (p_p * c.area_p - bench.external_force) / c.area_n
    amplitude, freq = args.amplitude, 0.5

    def commands(t):
        u = amplitude * np.sin(2 * np.pi * freq * t)
        return u, -u

    result = simulate(bench, commands, duration=args.duration, sample_time=args.sample_time,
                      substeps=args.substeps,
                      initial=InitialState(pressure_p=p_p, pressure_n=min(p_n, 7e5)))
    out.mkdir(parents=True, exist_ok=True)
    result.to_csv(out / "timeseries.csv")
    result.events_to_csv(out / "events.csv")
    fig = plot_drive(result, bench, title=f"Open loop: u_P = -u_N = {amplitude:g} V sin(2 pi "
                     f"{freq:g} Hz t)")
    fig.savefig(out / "simulation.png", dpi=110)
    kinds = [e.kind for e in result.events]
    summary = {k: kinds.count(k) for k in sorted(set(kinds))}
    print(f"simulated {args.duration:g} s at Ts = {args.sample_time * 1e3:g} ms: "
          f"events {json.dumps(summary)}; wrote {out / 'timeseries.csv'}, "
          f"{out / 'events.csv'}, {out / 'simulation.png'}")
    return 0


def _cmd_bench(args) -> int:
    bench = _bench(args.bench)
    text = bench.to_toml()
    if args.out:
        Path(args.out).write_text(text, encoding="utf-8")
        print(f"wrote {args.out}")
    else:
        sys.stdout.write(text)
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="pneumadrive", description="Electropneumatic servo drive with true "
                     "stick-slip: simulation, control and the paper's experiments.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    sim = sub.add_parser("simulate", help="open-loop simulation of the bench: CSV and figure")
    sim.add_argument("--bench", help="bench parameter file (TOML); default: the built-in bench")
    sim.add_argument("--out", default="out/simulate", help="output folder (default out/simulate)")
    sim.add_argument("--duration", type=float, default=10.0, help="[s] (default 10)")
    sim.add_argument("--amplitude", type=float, default=1.0, help="command amplitude [V] (default 1)")
    sim.add_argument("--sample-time", type=float, default=1e-3, help="Ts [s] (default 0.001)")
    sim.add_argument("--substeps", type=int, default=2, help="integration steps per sample (default 2)")
    sim.set_defaults(func=_cmd_simulate)
    b = sub.add_parser("bench", help="print (or write) a bench parameter file, validated")
    b.add_argument("--bench", help="bench file to validate and normalise; default: built-in")
    b.add_argument("--out", help="write to this file instead of printing")
    b.set_defaults(func=_cmd_bench)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    try:
        args = build_parser().parse_args(argv)
        return args.func(args)
    except (ParameterError, SimulationError) as exc:
        print(f"pneumadrive: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("pneumadrive: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
