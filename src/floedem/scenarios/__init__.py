"""Ready-made cases: each builds a Model and says how long to run it."""

from collections.abc import Callable

from floedem.scenarios.bohai import bohai
from floedem.scenarios.channel import channel
from floedem.scenarios.common import Scenario
from floedem.scenarios.jam import jam
from floedem.scenarios.vortex import vortex

SCENARIOS: dict[str, tuple[Callable[..., Scenario], str]] = {
    "channel": (channel, "Ice down a narrowing channel against a boom (paper Sec. 3.1, Table 1)"),
    "vortex": (vortex, "Ice in Flato's vortex wind field, 500 km box (paper Sec. 3.2)"),
    "jam": (jam, "Loose ice driven against a boom in a straight channel (jam theory check)"),
    "bohai-example": (
        bohai,
        "A Liaodong Bay-like sea: coastline, ice, wind, tide and SSH from shipped files",
    ),
}

__all__ = ["SCENARIOS", "Scenario", "bohai", "channel", "jam", "vortex"]
