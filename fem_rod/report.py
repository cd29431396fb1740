"""The summary of one run: the JSON object of ``fem-rod run --json`` and its text form.

A static solve (``run.mode = "static"``) has no gait: its gait keys are ``None``
and it reports the load factor reached and the end positions instead
(``load_factor``, ``tip_position``, ``tail_position``, ``tip_displacement``); a
dynamic run reports the final end positions too, with ``load_factor = None``.

Values are dimensionless (docs/theory/rod.md#theory-units: lengths in L, times in L/c). An SI scene
adds an ``si`` object with the same run in metres, seconds, newtons and watts
(``stride_m``, ``speed_m_per_s``, ``period_s``, ``efficiency``, ...).

``dt`` is the step the run took: ``numerics.dt`` rounded so that the duration
is a whole number of steps (an adaptive run: the mean accepted step).

Travel direction and its noise floor: a time scheme that does not conserve
momentum exactly drifts. On frictionless ground (κ2 = 0) the body must stay
where it is, yet the box drifts -7.4e-4 L per period at dt = T/50 with BDF2
(-4.0e-3 at T/25, -1.2e-4 at T/100) and -3.5e-2 with backward Euler, about
``(dt/T)^p (κ_max L)²`` L per period (p the scheme's order, κ_max the run's largest
curvature; the factor measured 0.6 to 1.9 over Q~ = 20 … 200, α~ = 0.1 … 10 and
T/25 … T/100). The floor is four times that estimate,
``stride_noise_floor = 4 (dt/T)^p (κ_max L)²`` L per period: below it the stride
is reported but ``travel_direction`` is null (no direction is claimed for motion
that may be numerical), with a note.
"""
from __future__ import annotations

import math
from typing import Optional

from fem_rod.io.results import finite_or_none, si_scales
from fem_rod.observables.gait import GaitMetrics
from fem_rod.validation.resolution import MIN_SAMPLES_PER_PERIOD, samples_per_period
from fem_rod.scene.model import Scene
from fem_rod.scene.units import dimensionless_groups
from fem_rod.simulation import Result

NOISE_FLOOR_FACTOR = 4.0
SCHEME_ORDER = {"backward_euler": 1, "bdf2": 2}


def stride_noise_floor(scene: Scene, step: float, max_curvature: float) -> float:
    """Strides below this (L per period) may be numerical drift (see the module docstring)."""
    order = SCHEME_ORDER.get(scene.numerics.scheme, 1)
    return NOISE_FLOOR_FACTOR * (step / scene.period) ** order * max_curvature ** 2


def summary(result: Result, gait: Optional[GaitMetrics]) -> dict:
    scene = result.scene
    static = scene.run.mode == "static"
    traj = result.trajectory
    out = {
        "scene": scene.name,
        "solver": result.solver,
        "protocol": scene.run.protocol,
        "status": result.status,
        "message": result.message,
        "dim": scene.dim,
        "N": scene.numerics.N,
        "dt": _step_used(result),
        "scheme": scene.numerics.scheme,
        "groups": {k: (None if math.isinf(v) else v) for k, v in dimensionless_groups(scene).items()},
        "period": scene.period,
        "t_end": float(result.trajectory.t[-1]),
        "wall_time_s": result.stats.wall_time_s,
        "n_steps": result.stats.n_steps,
        "substeps": result.stats.substeps,
        "rejected_steps": result.stats.rejected_steps,
        "newton_iterations": result.stats.newton_iterations,
        "solve_outcomes": {reason: {"count": o.count, "max_residual": finite_or_none(o.max_residual),
                                    "max_newton_step": finite_or_none(o.max_newton_step)}
                           for reason, o in result.stats.outcomes.items()},
        "setup_time_s": result.stats.setup_time_s,
        "mode": scene.run.mode,
        "load_steps": scene.run.load_steps if static else None,
        "load_factor": float(traj.t[-1]) if static else None,
        "tip_position": _finite_list(traj["r"][-1, -1]),
        "tail_position": _finite_list(traj["r"][-1, 0]),
        "tip_displacement": _finite_list(traj["r"][-1, -1] - traj["r"][0, -1]),
        "hooks": result.extras.get("hooks"),   # names of the Python hooks / controller of the run, if any
    }
    from fem_rod.observables.contact import contact_observables

    out.update(contact_observables(traj, scene))   # a ground that can be left (docs/environment.md); else nothing
    if scene.environment is not None and scene.environment.obstacles is not None:   # docs/obstacles.md §8
        from fem_rod.observables.obstacles import obstacle_contacts

        out["obstacles"] = obstacle_contacts(scene, traj, at_cells=result.solver == "box")
    keys = ("stride", "stride_per_period", "travel_direction", "efficiency", "shape_ratio", "max_curvature",
            "curvature_amplitude", "amplitude_to_wavelength", "curvature_wave_direction", "speed",
            "mean_velocity", "thrust", "drag", "muscle_power", "periodic", "steady", "periodicity_residual",
            "drift_estimate", "wavelength", "frequency", "wave_speed_body", "slip", "cost_of_transport",
            "periods_measured", "window", "notes")
    if gait is None or static:   # a static solve has no gait, whatever was measured
        out.update({k: None for k in keys})
        out["steady"] = False
        out["stride_noise_floor"] = None
        si = si_summary(scene, out)
        if si is not None:
            out["si"] = si
        return out
    values = gait.to_dict()
    for key in keys:
        value = values[key]
        if isinstance(value, float):
            value = finite_or_none(value)
        elif isinstance(value, (list, tuple)) and value and isinstance(value[0], float):
            value = [finite_or_none(v) for v in value]
        out[key] = value
    floor = stride_noise_floor(scene, out["dt"], gait.max_curvature)
    out["stride_noise_floor"] = finite_or_none(floor)
    out["notes"] = list(out["notes"] or [])
    if out["stride"] is not None and abs(out["stride"]) < floor and out["travel_direction"] is not None:
        out["travel_direction"] = None
        out["notes"].append(f"|stride| {abs(out['stride']):.2g} L per period is below the noise floor {floor:.2g} of "
                            f"this time step and scheme: no travel direction is reported (thrust, drag and "
                            f"efficiency are projected on a direction that may be numerical)")
    samples = samples_per_period(scene)
    if samples is not None and samples < MIN_SAMPLES_PER_PERIOD:
        out["notes"].append(f"only {samples:.3g} samples recorded per period (numerics.output_every = "
                            f"{scene.numerics.output_every}): the stride is measured at period boundaries, but the "
                            f"shape ratio, curvature and powers are sampled coarsely (at least "
                            f"{MIN_SAMPLES_PER_PERIOD} per period resolve them)")
    si = si_summary(scene, out)
    if si is not None:
        out["si"] = si
    return out


def si_summary(scene: Scene, data: dict) -> Optional[dict]:
    """The run in SI units (an SI scene only): stride_m, speed_m_per_s, period_s, efficiency, ..."""
    scales = si_scales(scene.scales)
    if scales is None:
        return None
    L, time, speed = scales["length_m"], scales["time_s"], scales["speed_m_per_s"]
    force, power = scales["force_N"], scales["power_W"]
    scaled = lambda key, factor: None if data.get(key) is None else data[key] * factor  # noqa: E731
    vector = lambda key, factor: None if data.get(key) is None else [  # noqa: E731
        None if v is None else v * factor for v in data[key]]
    return {
        "stride_m": scaled("stride", L), "stride_per_period_m": vector("stride_per_period", L),
        "speed_m_per_s": scaled("speed", speed), "mean_velocity_m_per_s": vector("mean_velocity", speed),
        "period_s": scaled("period", time), "dt_s": scaled("dt", time), "t_end_s": scaled("t_end", time),
        "efficiency": data.get("efficiency"), "thrust_N": scaled("thrust", force), "drag_N": scaled("drag", force),
        "muscle_power_W": scaled("muscle_power", power), "max_curvature_per_m": scaled("max_curvature", 1.0 / L),
        "stride_noise_floor_m": scaled("stride_noise_floor", L),
        "tip_position_m": vector("tip_position", L), "tail_position_m": vector("tail_position", L),
        "scales": scales,
    }


def _step_used(result: Result) -> float:
    """The step the run took (fixed: numerics.dt rounded to a whole number of steps; adaptive: the mean)."""
    scene = result.scene
    if scene.run.mode == "static":
        return scene.numerics.dt
    if scene.numerics.adaptive and result.stats.n_steps > 0:
        return float(result.trajectory.t[-1] - result.trajectory.t[0]) / result.stats.n_steps
    return scene.time_step


def _finite_list(vector) -> list:
    return [finite_or_none(float(v)) for v in vector]


def format_summary(data: dict) -> str:
    fmt = lambda v, spec=".4g": "n/a" if v is None else format(v, spec)  # noqa: E731
    if data.get("mode") == "static":
        run = f"static solve, N = {data['N']}"
    else:
        si = data.get("si") or {}
        step = f"{si['dt_s']:g} s = {data['dt']:g} L/c" if si.get("dt_s") is not None else f"{data['dt']:g}"
        run = f"protocol {data['protocol']}, N = {data['N']}, dt = {step} ({data['scheme']})"
    lines = [f"scene {data['scene']!r}: solver {data['solver']}, {run}, status {data['status']}"]
    if data["message"]:
        lines.append(f"  {data['message']}")
    lines.append("  groups: " + ", ".join(f"{k} = {'inf' if v is None else format(v, 'g')}"
                                          for k, v in data["groups"].items()))
    if data.get("stride") is not None:
        per = ", ".join(fmt(v, "+.4f") for v in data["stride_per_period"])
        direction = data["travel_direction"]
        lines += [
            f"  stride        {fmt(data['stride'], '+.5f')} L per period (+ = the way the torque wave travels)",
            f"  per period    [{per}] over t = {data['window'][0]:g} … {data['window'][1]:g}",
            f"  travel dir.   {'none' if direction is None else '(' + ', '.join(f'{c:+.3f}' for c in direction) + ')'}"
            f", speed {fmt(data['speed'])}",
            f"  efficiency    {fmt(data['efficiency'])}  (thrust {fmt(data['thrust'])}, drag {fmt(data['drag'])}, "
            f"muscle power {fmt(data['muscle_power'])})",
            f"  shape ratio   {fmt(data['shape_ratio'])}  d_tail/d_head",
            f"  curvature     max {fmt(data['max_curvature'])}, amplitude {fmt(data['curvature_amplitude'])}; "
            f"amplitude/wavelength {fmt(data['amplitude_to_wavelength'])}",
            f"  periodic      {'no' if data['periodic'] is None else str(data['periodic']) + ' T'}; "
            f"steady {data['steady']} (residual {fmt(data['periodicity_residual'], '.2e')})",
        ]
        si = data.get("si")
        if si is not None:
            lines.append(f"  in SI         stride {fmt(si['stride_m'], '+.4g')} m per period of {fmt(si['period_s'])} s, "
                         f"speed {fmt(si['speed_m_per_s'])} m/s, muscle power {fmt(si['muscle_power_W'])} W, "
                         f"thrust {fmt(si['thrust_N'])} N, dt {fmt(si['dt_s'])} s")
        lines += [f"  note: {note}" for note in data["notes"]]
    if data.get("mode") == "static":
        xyz = lambda v: "n/a" if v is None or None in v else "(" + ", ".join(f"{c:+.6g}" for c in v) + ")"  # noqa: E731
        lines += [
            f"  static solve  load factor {fmt(data['load_factor'])} in {data['load_steps']} steps",
            f"  tip (head)    {xyz(data['tip_position'])}, displacement {xyz(data['tip_displacement'])}",
            f"  tail          {xyz(data['tail_position'])}",
        ]
    contacts = data.get("obstacles")
    if contacts:
        most = contacts["contacts"][0] if contacts["contacts"] else None
        lines.append(f"  obstacles     touched {contacts['touched']} of {contacts['count']}, in contact "
                     f"{100 * contacts['fraction_in_contact']:.3g} % of the time"
                     + (f"; most loaded {most['obstacle']} (peak {most['peak_force']:.4g}, "
                        f"{most['time_in_contact']:.4g} in contact)" if most else ""))
    steps = "load steps" if data.get("mode") == "static" else "steps"
    lines.append(f"  {data['n_steps']} {steps} ({data['rejected_steps']} rejected), {data['newton_iterations']} "
                 f"Newton iterations, {data['wall_time_s']:.2f} s")
    lines.append("  solves (count; worst scaled residual and full Newton step):")
    for reason, outcome in data["solve_outcomes"].items():
        lines.append(f"    {reason}: {outcome['count']}; residual {fmt(outcome['max_residual'], '.1e')}, "
                     f"Newton step {fmt(outcome['max_newton_step'], '.1e')}")
    return "\n".join(lines)
