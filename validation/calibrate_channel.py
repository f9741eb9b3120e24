"""Calibrate the two channel lengths the paper does not give (run once; results recorded).

The paper reports that the ice front leaves the bell mouth after 2.1 d and reaches the boom
after 4.5 d. Until it meets the boom the front drifts freely (nothing is ahead of it), so each
length is the distance a free particle of the initial ice drifts, from rest, in the preset's
wind and current: the bell mouth from 0 to 2.1 d, the narrow section from 2.1 d to 4.5 d.
This script integrates that free drift with floedem itself (same scheme, automatic time step)
and prints the lengths, which ``floedem.scenarios.channel.CHANNEL_PRESETS`` records (to 0.1 km).

    python validation/calibrate_channel.py
"""

from __future__ import annotations

from floedem import DragParameters, Model, ModelParameters, ParticleState, UniformField
from floedem.scenarios.channel import (
    CHANNEL_PRESETS,
    CURRENT_SPEED,
    FRONT_LEAVES_BELL_MOUTH,
    FRONT_REACHES_BOOM,
    WIND_SPEED,
    free_drift_speed,
)
from floedem.simulation import Simulation


def front_distance(parameters: ModelParameters, time: float) -> float:
    """Distance (m) a free particle of the initial ice drifts from rest in ``time`` seconds."""
    state = ParticleState.from_floes([[0.0, 0.0]], 1000.0, 0.8, 0.2)
    model = Model(
        state,
        parameters,
        wind=UniformField(WIND_SPEED, 0.0),
        current=UniformField(CURRENT_SPEED, 0.0),
    )
    Simulation(model, stop_time=time).run()
    return float(state.position[0, 0])


def main() -> None:
    for name, spec in CHANNEL_PRESETS.items():
        parameters = ModelParameters(
            drag=DragParameters(air_drag_coefficient=spec["air_drag_coefficient"])
        )
        bell = front_distance(parameters, FRONT_LEAVES_BELL_MOUTH)
        boom = front_distance(parameters, FRONT_REACHES_BOOM)
        speed = free_drift_speed(parameters, WIND_SPEED, CURRENT_SPEED)
        print(
            f"{name}: free drift {speed:.4f} m/s; bell mouth {bell / 1e3:.1f} km, narrow section "
            f"{(boom - bell) / 1e3:.1f} km (recorded: {spec['bell_mouth_length'] / 1e3:.1f} km, "
            f"{spec['narrow_length'] / 1e3:.1f} km)"
        )


if __name__ == "__main__":
    main()
