"""Speed of the closed-loop evaluator, side by side with python-control and scipy.

The benchmark design (``designs/benchmark_quarter_skyhook.toml``: seed 002's quarter
car, the Shen MR damper, on/off skyhook at 1 kHz, ISO 8608 class C at 20 m/s, 10 s)
is run five ways in one process, on the same road realisation:

- mrcontrol's loop, built once and run many times, on the CasADi virtual machine and
  compiled to C (the path ``simulate`` takes by default where a C compiler is found,
  ``default_path``; its time is ``ms_per_run``; the batch below uses it too);
- the same loop written by hand in C (``benchmarks/quarter_car_reference.c``, in the package's files: compiled
  with ``-O2`` and the parameters as constants), the reference of ``default_over_c``;
- the same closed loop written as a python-control user would: the quarter car and
  the damper as a ``control.NonlinearIOSystem`` in numpy, integrated by
  ``control.input_output_response`` over each controller sample with the command held;
- the same numpy right-hand side with ``scipy.integrate.solve_ivp`` over each sample.

The reference paths use tolerances tight enough to give the same indices within 0.5 %,
which the benchmark checks and reports. Then a batch of runs on different road seeds
is spread over a process pool, with one worker and with every core, to measure the
throughput and how it scales; and the same batch on one road realisation per worker,
the simulation alone (a road realisation is a large FFT, bound by memory bandwidth,
and scales worse than the simulation). It also measures the cost of 1, 10 and 100 s of
road (realisation and simulation, on the default path) and the flexible half car of
seed 001 (MR-VSC, 5 kHz) as its design file runs it (the exponential integrator at four sub-steps), on
RK4 at 10 sub-steps (its reference run) and on the exponential integrator at one and at four
(docs/closedloop.md), against the quarter car per simulated second, measured in turn in one run
(``flexible_over_quarter``, ``flexible_over_quarter_rk4``, ``flexible_over_quarter_exponential``,
``flexible_over_quarter_exponential_4``).
Run it with ``mrcontrol bench`` (``--json`` for scripts).
"""

from __future__ import annotations

import concurrent.futures
import functools
import multiprocessing
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from . import library

__all__ = ["C_SOURCE", "DESIGN", "FLEXIBLE", "batch", "c_reference", "format_result", "numpy_quarter_car",
           "python_control_run", "run", "scipy_run"]

DESIGN = library.designs.path("benchmark_quarter_skyhook")
FLEXIBLE = library.designs.path("stutz2011")
C_SOURCE = library.FOLDER / "benchmarks" / "quarter_car_reference.c"
SIGNALS = ("body_displacement", "body_acceleration", "suspension_deflection", "tyre_deflection")


def _study():
    from mrcontrol.study import load_study

    return load_study(DESIGN)


def _road(study, loop, seed):
    scenario = study.scenarios["iso_c_20"]
    time_grid = loop.time_grid(scenario.duration)
    from mrcontrol.study import road_inputs

    return time_grid, road_inputs(loop.vehicle, scenario.road, time_grid, scenario.speed, seed)


def _indices(signals: dict, dt: float) -> dict:
    from mrcontrol.indices import signal_indices

    return signal_indices({name: signals[name] for name in SIGNALS}, dt)


def _worst_difference(found: dict, reference: dict) -> float:
    return max(abs(found[s][k] / reference[s][k] - 1) for s in reference for k in reference[s])


# -- the closed loop as a python-control user writes it ------------------------------------------------
def numpy_quarter_car(vehicle, damper):
    """``rates(x, current, road, road_velocity)`` and ``signals(...)`` in plain numpy.

    States ``[z_s, z_u, v_s, v_u, y, h]``; the Shen damper (seed 002 Eqs. 4-7) replaces
    the passive damper; its static force ``k1 (0 - x0)`` is carried by the equilibrium.
    """
    body, corner = vehicle.parameters.body, vehicle.parameters.corners[0]
    ms, mu, ks = body.mass, corner.wheel_mass, corner.suspension_stiffness
    kt, ct = corner.tyre_stiffness, corner.tyre_damping
    d = damper

    def damper_force(x, current):
        stroke, velocity, y, h = x[0] - x[1], x[2] - x[3], x[4], x[5]
        c1 = d.c1a + d.c1b * current
        c0 = d.c0a + d.c0b * current
        alpha = d.alpha_a + d.alpha_b * current
        y_rate = (alpha * h + c0 * velocity + d.k0 * (stroke - y)) / (c0 + c1)
        relative = velocity - y_rate
        h_rate = (-d.gamma * abs(relative) * h * abs(h) ** (d.n - 1) - d.beta * relative * abs(h) ** d.n
                  + d.A * relative)
        return c1 * y_rate + d.k1 * stroke, y_rate, h_rate

    def rates(x, current, road, road_velocity):
        force, y_rate, h_rate = damper_force(x, current)
        spring = ks * (x[0] - x[1])
        tyre = kt * (x[1] - road) + ct * (x[3] - road_velocity)
        return np.array([x[2], x[3], (-spring - force) / ms, (spring + force - tyre) / mu, y_rate, h_rate])

    def signals(x, current, road, road_velocity):
        acceleration = rates(x, current, road, road_velocity)[2]
        return {"body_displacement": x[0], "body_acceleration": acceleration,
                "suspension_deflection": x[0] - x[1], "tyre_deflection": x[1] - road,
                "body_velocity": x[2], "suspension_velocity": x[2] - x[3]}

    return rates, signals


def _sampled_run(step, rates, signals, time_grid, inputs, high):
    """The sampled on/off skyhook loop around an integrator ``step(x, current, k) -> x``."""
    x = np.zeros(6)
    current = 0.0
    recorded = {name: [] for name in SIGNALS}
    road, road_velocity = inputs["road"], inputs["road_velocity"]
    for k in range(len(time_grid) - 1):
        now = signals(x, current, road[k], road_velocity[k])
        current = high if now["body_velocity"] * now["suspension_velocity"] > 0 else 0.0
        after = signals(x, current, road[k], road_velocity[k])
        for name in SIGNALS:
            recorded[name].append(after[name])
        x = step(x, current, k)
    return {name: np.array(values) for name, values in recorded.items()}


def python_control_run(vehicle, damper, time_grid, inputs, rtol=1e-8, atol=1e-10):
    """The loop with ``control.input_output_response`` over each sample."""
    import control

    rates, signals = numpy_quarter_car(vehicle, damper)
    system = control.nlsys(lambda t, x, u, params: rates(x, u[0], u[1], u[2]), None,
                           inputs=["current", "road", "road_velocity"], states=6, name="quarter_car")
    road, road_velocity = inputs["road"], inputs["road_velocity"]

    def step(x, current, k):
        span = time_grid[k: k + 2]
        u = np.array([[current, current], road[k: k + 2], road_velocity[k: k + 2]])
        response = control.input_output_response(system, span, u, x, solve_ivp_method="LSODA",
                                                 solve_ivp_kwargs={"rtol": rtol, "atol": atol})
        return response.states[:, -1]

    return _sampled_run(step, rates, signals, time_grid, inputs, damper.command_range[1])


def scipy_run(vehicle, damper, time_grid, inputs, rtol=1e-8, atol=1e-10):
    """The loop with ``scipy.integrate.solve_ivp`` over each sample."""
    import scipy.integrate

    rates, signals = numpy_quarter_car(vehicle, damper)
    road, road_velocity = inputs["road"], inputs["road_velocity"]
    dt = time_grid[1] - time_grid[0]

    def step(x, current, k):
        slope = (road[k + 1] - road[k]) / dt, (road_velocity[k + 1] - road_velocity[k]) / dt

        def right_hand_side(t, state):
            s = t - time_grid[k]
            return rates(state, current, road[k] + slope[0] * s, road_velocity[k] + slope[1] * s)

        return scipy.integrate.solve_ivp(right_hand_side, time_grid[k: k + 2], x, method="LSODA",
                                         rtol=rtol, atol=atol).y[:, -1]

    return _sampled_run(step, rates, signals, time_grid, inputs, damper.command_range[1])


# -- the closed loop written by hand in C ------------------------------------------------------------
def c_reference(vehicle, damper, time_grid, inputs, substeps: int, repeats: int) -> tuple[float, float] | None:
    """Compile and run ``quarter_car_reference.c``; ``(median ms per run, rms body acceleration)``,
    or None without a C compiler."""
    from mrcontrol.compiled import compiler_command

    command = compiler_command()
    if command is None:
        return None
    body, corner = vehicle.parameters.body, vehicle.parameters.corners[0]
    d = damper
    constants = {"MS": body.mass, "MU": corner.wheel_mass, "KS": corner.suspension_stiffness,
                 "KT": corner.tyre_stiffness, "CT": corner.tyre_damping, "C1A": d.c1a, "C1B": d.c1b,
                 "C0A": d.c0a, "C0B": d.c0b, "ALPHA_A": d.alpha_a, "ALPHA_B": d.alpha_b, "K0": d.k0, "K1": d.k1,
                 "GAMMA": d.gamma, "BETA": d.beta, "A_BW": d.A, "N_EXP": d.n, "CURRENT_MAX": d.command_range[1],
                 "DT": time_grid[1] - time_grid[0], "SUBSTEPS": substeps}
    with tempfile.TemporaryDirectory() as folder:
        binary, road = Path(folder) / "reference", Path(folder) / "road.bin"
        np.concatenate([inputs["road"], inputs["road_velocity"]]).astype(float).tofile(road)
        subprocess.run([*command, "-O2", "-o", str(binary), str(C_SOURCE), "-lm",
                        *[f"-D{name}={float(value)!r}" for name, value in constants.items()]], check=True)
        found = subprocess.run([str(binary), str(road), str(len(time_grid)), str(repeats)], check=True,
                               capture_output=True, text=True).stdout.split()
    return float(found[0]), float(found[1])


# -- the batch ----------------------------------------------------------------------------------------
_WORKER: dict = {}


def _worker_run(seed: int, fixed_road: bool = False) -> float:
    if "loop" not in _WORKER:  # each worker builds and compiles the loop once
        from mrcontrol.closedloop import ClosedLoop

        study = _study()
        nominal = study.closed_loop("skyhook")
        _WORKER["study"] = study
        _WORKER["loop"] = ClosedLoop(nominal.vehicle, dampers=nominal.dampers,
                                     controller=study.designs["skyhook"].controller,
                                     sample_time=nominal.sample_time, compile=_WORKER.get("compile"))
    study, loop = _WORKER["study"], _WORKER["loop"]
    if fixed_road:  # the simulation alone, on one road realised once per worker
        if "road" not in _WORKER:
            _WORKER["road"] = _road(study, loop, 1)
        time_grid, inputs = _WORKER["road"]
    else:
        time_grid, inputs = _road(study, loop, seed)
    return float(np.sqrt(np.mean(loop.simulate(time_grid, inputs)["body_acceleration"] ** 2)))


def _warm_up(fixed_road: bool) -> None:
    """Build the worker's loop, then hold the worker a moment so the next warm-up goes to another."""
    _worker_run(0, fixed_road)
    time.sleep(1.0)


def _set_compile(compile: bool) -> None:
    _WORKER["compile"] = compile


def batch(runs: int, workers: int, fixed_road: bool = False, compile: bool = True) -> tuple[float, list[float]]:
    """Wall time of ``runs`` runs over ``workers`` processes, each realising its road (or,
    with ``fixed_road``, reusing one)."""
    # fresh processes ("spawn"): forked ones inherit this process's state and scale worse
    context = multiprocessing.get_context("spawn")
    with concurrent.futures.ProcessPoolExecutor(max_workers=workers, mp_context=context,
                                                initializer=_set_compile, initargs=(compile,)) as pool:
        list(pool.map(_warm_up, [fixed_road] * workers))  # every worker builds its loop before the clock
        start = time.perf_counter()
        values = list(pool.map(_worker_run, range(1000, 1000 + runs), [fixed_road] * runs,
                               chunksize=max(1, runs // (8 * workers))))
    return time.perf_counter() - start, values


def _median_ms(function, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return 1e3 * statistics.median(times)


#: what the benchmark is measuring, said on standard error (``mrcontrol bench --quiet``: not said)
SAY = True


def _say(text: str) -> None:
    if SAY:
        print(f"bench: {text}", file=sys.stderr, flush=True)


def _per_horizon(loop, study, compile: bool, repeats: int) -> dict:
    """Road realisation and simulation of 1, 10 and 100 s of the benchmark's road (ms)."""
    found = {}
    for seconds in (1, 10, 100):
        time_grid = loop.time_grid(float(seconds))
        from mrcontrol.study import road_inputs

        scenario = study.scenarios["iso_c_20"]
        inputs = road_inputs(loop.vehicle, scenario.road, time_grid, scenario.speed, 1)
        count = max(3, repeats // (4 if seconds == 100 else 1))
        road_ms = _median_ms(functools.partial(road_inputs, loop.vehicle, scenario.road, time_grid, scenario.speed, 1),
                             count)
        simulation_ms = _median_ms(functools.partial(loop.simulate, time_grid, inputs), count)
        found[str(seconds)] = {"road_ms": road_ms, "simulation_ms": simulation_ms, "total_ms": road_ms + simulation_ms}
    return found


#: the flexible half car's figures are medians of this many runs of each path, taken in turn
FLEXIBLE_REPEATS = 5


#: the flexible half car's paths: the design file's (RK4 at the 10 sub-steps the stiff dampers take), the
#: exponential integrator at one sub-step and at four (where the clipped sliding-mode law's peaks hold)
FLEXIBLE_PATHS: dict[str, dict] = {
    "file": {}, "rk4": {"designs.MR-VSC.integrator": "rk4", "designs.MR-VSC.substeps": 10},
    "exponential": {"designs.MR-VSC.integrator": "exponential", "designs.MR-VSC.substeps": 1},
    "exponential_4": {"designs.MR-VSC.integrator": "exponential", "designs.MR-VSC.substeps": 4}}


def _flexible_per_second(compile: bool, quarter, quarter_inputs) -> dict:
    """The flexible half car of seed 001 (MR-VSC on the paved road, 5 kHz) on each of :data:`FLEXIBLE_PATHS`
    against the quarter car, ms per simulated second: a 2-s flexible run on each and the benchmark's 10-s
    quarter-car run, in turn (a slow moment of a shared machine falls on all), medians, a path whose loop is
    another's (the same integrator and sub-steps) timed once; the largest index difference of the two
    exponential paths from RK4's (the reference run)."""
    from mrcontrol.study import RunOptions, load_study, road_inputs

    loops: dict[str, tuple] = {}
    runs: dict = {}
    twins: dict[str, str] = {}
    for path, overrides in FLEXIBLE_PATHS.items():
        study = load_study(FLEXIBLE, overrides=overrides).with_overrides(duration=2.0)
        scenario = study.scenarios["paved_flexible"]
        loop = study.closed_loop("MR-VSC", scenario.model, options=RunOptions(compile=compile))
        twin = next((other for other, (built, *_) in loops.items()
                     if (built.integrator, built.substeps) == (loop.integrator, loop.substeps)), None)
        if twin is not None:   # another path's loop (the file's path is one of the others): timed once
            twins[path] = twin
            continue
        time_grid = loop.time_grid(scenario.duration)
        inputs = road_inputs(loop.vehicle, scenario.road, time_grid, scenario.speed, scenario.seed)
        runs[path] = loop.simulate(time_grid, inputs)   # built (or loaded) and run once
        loops[path] = (loop, time_grid, inputs, scenario.duration)
    quarter_time, quarter_road = quarter_inputs
    times: dict[str, list[float]] = {"quarter_car": [], **{path: [] for path in loops}}
    for _ in range(FLEXIBLE_REPEATS):
        start = time.perf_counter()
        quarter.simulate(quarter_time, quarter_road)
        times["quarter_car"].append((time.perf_counter() - start) / quarter_time[-1])
        for path, (loop, time_grid, inputs, duration) in loops.items():
            start = time.perf_counter()
            loop.simulate(time_grid, inputs)
            times[path].append((time.perf_counter() - start) / duration)
    for path, twin in twins.items():
        times[path], runs[path] = times[twin], runs[twin]
    per_second = {name: 1e3 * statistics.median(values) for name, values in times.items()}
    dt = loops["file"][0].sample_time
    names = ("driver_acceleration", "seat_base_acceleration", "front_suspension_deflection", "front_tyre_deflection")
    from mrcontrol.indices import signal_indices

    found = {path: signal_indices({n: response[n] for n in names}, dt) for path, response in runs.items()}
    return {"quarter_car": per_second["quarter_car"], "flexible_half_car": per_second["file"],
            "flexible_half_car_rk4": per_second["rk4"], "flexible_half_car_exponential": per_second["exponential"],
            "flexible_half_car_exponential_4": per_second["exponential_4"],
            "difference": _worst_difference(found["exponential"], found["rk4"]),
            "difference_4": _worst_difference(found["exponential_4"], found["rk4"])}


def run(repeats: int = 20, batch_runs: int = 1000, reference: bool = True, compile: bool | None = None,
        quiet: bool = False) -> dict:
    """Measure everything; returns the figures (milliseconds, runs per second, ratios).

    ``quiet``: the stages are not said on standard error.

    ``compile``: the default path (None: :func:`mrcontrol.compiled.default_compile`).
    """
    global SAY
    SAY = not quiet
    from mrcontrol import compiled
    from mrcontrol.closedloop import ClosedLoop

    default = compiled.default_compile() if compile is None else compile
    study = _study()
    loop = study.closed_loop("skyhook")
    time_grid, inputs = _road(study, loop, seed=1)
    dt = time_grid[1] - time_grid[0]
    result = {"design": str(DESIGN.relative_to(library.FOLDER)), "duration_s": float(time_grid[-1]),
              "sample_time_s": dt, "substeps": loop.substeps, "cores": os.cpu_count(),
              "default_path": "compiled" if default else "vm"}

    def build(compile):
        return ClosedLoop(loop.vehicle, dampers=loop.dampers, controller=study.designs["skyhook"].controller,
                          sample_time=loop.sample_time, substeps=loop.substeps, compile=compile)

    _say("the loop on the virtual machine")
    start = time.perf_counter()
    vm = build(False)
    response = vm.simulate(time_grid, inputs)
    result["build_and_first_run_ms"] = 1e3 * (time.perf_counter() - start)
    result["vm_ms_per_run"] = _median_ms(lambda: vm.simulate(time_grid, inputs), repeats)
    result["road_realisation_ms"] = _median_ms(lambda: _road(study, loop, seed=1), max(3, repeats // 4))
    ours = _indices(response.signals, dt)
    fast = vm
    if default:
        _say("the compiled loop")
        fast = build(True)
        start = time.perf_counter()
        compiled_response = fast.simulate(time_grid, inputs)
        result["compiled_build_and_first_run_ms"] = 1e3 * (time.perf_counter() - start)
        result["compiled_ms_per_run"] = _median_ms(lambda: fast.simulate(time_grid, inputs), repeats)
        result["compiled_difference"] = _worst_difference(_indices(compiled_response.signals, dt), ours)
    result["ms_per_run"] = result["compiled_ms_per_run"] if default else result["vm_ms_per_run"]

    _say("the same loop written by hand in C")
    by_c = c_reference(loop.vehicle, loop.dampers["wheel"], time_grid,
                       {"road": inputs["road"], "road_velocity": inputs["road_velocity"]}, loop.substeps, repeats)
    if by_c is not None:
        result["c_ms_per_run"] = by_c[0]
        result["c_difference"] = abs(by_c[1] / ours["body_acceleration"]["rms"] - 1)
        result["default_over_c"] = result["ms_per_run"] / by_c[0]

    _say("1, 10 and 100 s of road; the flexible half car on RK4 and on the exponential integrator at 1 and 4")
    result["horizons"] = _per_horizon(fast, study, default, repeats)
    flexible = _flexible_per_second(default, fast, (time_grid, inputs))
    result["ms_per_simulated_second"] = {name: flexible[name] for name in
                                         ("quarter_car", "flexible_half_car", "flexible_half_car_rk4",
                                          "flexible_half_car_exponential", "flexible_half_car_exponential_4")}
    result["flexible_over_quarter"] = flexible["flexible_half_car"] / flexible["quarter_car"]
    result["flexible_over_quarter_rk4"] = flexible["flexible_half_car_rk4"] / flexible["quarter_car"]
    result["flexible_over_quarter_exponential"] = flexible["flexible_half_car_exponential"] / flexible["quarter_car"]
    result["flexible_over_quarter_exponential_4"] = (flexible["flexible_half_car_exponential_4"]
                                                     / flexible["quarter_car"])
    result["flexible_exponential_speedup"] = (flexible["flexible_half_car_rk4"]
                                              / flexible["flexible_half_car_exponential"])
    result["flexible_exponential_difference"] = flexible["difference"]
    result["flexible_exponential_4_difference"] = flexible["difference_4"]

    if reference:
        _say("python-control and scipy (slow)")
        damper = loop.dampers["wheel"]
        start = time.perf_counter()
        by_python_control = python_control_run(loop.vehicle, damper, time_grid, inputs)
        result["python_control_ms_per_run"] = 1e3 * (time.perf_counter() - start)
        start = time.perf_counter()
        by_scipy = scipy_run(loop.vehicle, damper, time_grid, inputs)
        result["scipy_ms_per_run"] = 1e3 * (time.perf_counter() - start)
        result["python_control_difference"] = _worst_difference(ours, _indices(by_python_control, dt))
        result["scipy_difference"] = _worst_difference(ours, _indices(by_scipy, dt))
        result["speedup_vs_python_control"] = result["python_control_ms_per_run"] / result["ms_per_run"]
        result["speedup_vs_scipy"] = result["scipy_ms_per_run"] / result["ms_per_run"]

    if batch_runs:
        workers = os.cpu_count() or 1
        single_runs = max(workers, batch_runs // workers)
        _say(f"a batch of {single_runs} runs on one worker, then {batch_runs} on {workers}, twice, alternately")
        # alternately and twice: the best of each, so that a slow moment of a shared machine falls on both
        one_time = all_time = float("inf")
        for _ in range(2):
            one_time = min(one_time, batch(single_runs, 1, compile=default)[0])
            found, values = batch(batch_runs, workers, compile=default)
            all_time = min(all_time, found)
        result["batch_runs"] = batch_runs
        result["batch_workers"] = workers
        result["runs_per_second_one_worker"] = single_runs / one_time
        result["runs_per_second_batch"] = batch_runs / all_time
        result["batch_scaling"] = result["runs_per_second_batch"] / result["runs_per_second_one_worker"]
        result["batch_body_acceleration_rms_spread"] = [min(values), max(values)]
        _say("the same batches on one road realisation per worker")
        one_time = all_time = float("inf")
        for _ in range(2):
            one_time = min(one_time, batch(single_runs, 1, fixed_road=True, compile=default)[0])
            all_time = min(all_time, batch(batch_runs, workers, fixed_road=True, compile=default)[0])
        result["simulation_runs_per_second_one_worker"] = single_runs / one_time
        result["simulation_runs_per_second_batch"] = batch_runs / all_time
        result["simulation_batch_scaling"] = (result["simulation_runs_per_second_batch"]
                                              / result["simulation_runs_per_second_one_worker"])
    return result


def format_result(result: dict) -> str:
    """The figures as text."""
    lines = [f"benchmark: {result['design']}, {result['duration_s']:.0f} s at {1 / result['sample_time_s']:.0f} Hz, "
             f"{result['substeps']} RK4 sub-step(s) per sample, {result['cores']} core(s)"]
    labels = [
        ("build_and_first_run_ms", "build + first run (VM)", "ms"),
        ("vm_ms_per_run", "per 10-s run (CasADi VM, median)", "ms"),
        ("compiled_build_and_first_run_ms", "build (or load) + first run, compiled", "ms"),
        ("compiled_ms_per_run", "per 10-s run (compiled, median)", "ms"),
        ("ms_per_run", f"per 10-s run, default path ({result.get('default_path')})", "ms"),
        ("c_ms_per_run", "per 10-s run, hand-written C (-O2)", "ms"),
        ("default_over_c", "default path / hand-written C", "x"),
        ("road_realisation_ms", "road realisation (per run)", "ms"),
        ("flexible_over_quarter", "flexible half car (its file: exponential, 4 sub-steps) / quarter car per s", "x"),
        ("flexible_over_quarter_rk4", "the same, flexible car on RK4 at 10 (the reference run)", "x"),
        ("flexible_over_quarter_exponential", "the same, flexible car on the exponential integrator at 1", "x"),
        ("flexible_over_quarter_exponential_4", "the same, the exponential integrator at 4", "x"),
        ("flexible_exponential_speedup", "flexible half car, RK4 at 10 / exponential at 1", "x"),
        ("flexible_exponential_difference", "largest index difference, exponential at 1 vs RK4", ""),
        ("flexible_exponential_4_difference", "largest index difference, exponential at 4 vs RK4", ""),
        ("python_control_ms_per_run", "python-control input_output_response", "ms"),
        ("scipy_ms_per_run", "scipy solve_ivp", "ms"),
        ("speedup_vs_python_control", "speed-up over python-control", "x"),
        ("speedup_vs_scipy", "speed-up over scipy", "x"),
        ("python_control_difference", "largest index difference vs python-control", ""),
        ("scipy_difference", "largest index difference vs scipy", ""),
        ("runs_per_second_one_worker", "batch, one worker", "runs/s"),
        ("runs_per_second_batch", "batch, all workers", "runs/s"),
        ("batch_scaling", "batch scaling", "x"),
        ("simulation_runs_per_second_one_worker", "batch without road realisation, one worker", "runs/s"),
        ("simulation_runs_per_second_batch", "batch without road realisation, all workers", "runs/s"),
        ("simulation_batch_scaling", "batch scaling without road realisation", "x"),
    ]
    for key, label, unit in labels:
        if key in result:
            value = result[key]
            text = f"{value:.2%}" if key.endswith("difference") else f"{value:.4g} {unit}"
            lines.append(f"  {label:<46} {text}")
    for seconds, figures in result.get("horizons", {}).items():
        lines.append(f"  {seconds + ' s of road: realisation + simulation':<46} "
                     f"{figures['road_ms']:.4g} + {figures['simulation_ms']:.4g} ms")
    return "\n".join(lines)
