"""Ready-made cases: each builds a Model and says how long to run it.

Each scenario's file declares a :class:`ScenarioSpec` (its settings, defaults, presets and
checks); this registry is all that the configuration and the command line know of them. A new
scenario is a new file here and one entry below.
"""

from floedem.scenarios.bohai import SPEC as BOHAI
from floedem.scenarios.bohai import bohai
from floedem.scenarios.bohai_winter import SPEC as BOHAI_WINTER
from floedem.scenarios.bohai_winter import bohai_winter
from floedem.scenarios.channel import SPEC as CHANNEL
from floedem.scenarios.channel import channel
from floedem.scenarios.common import Scenario, ScenarioSpec
from floedem.scenarios.jam import SPEC as JAM
from floedem.scenarios.jam import jam
from floedem.scenarios.landfast import SPEC as LANDFAST
from floedem.scenarios.landfast import landfast
from floedem.scenarios.vortex import SPEC as VORTEX
from floedem.scenarios.vortex import vortex

SCENARIOS: dict[str, ScenarioSpec] = {
    spec.name: spec for spec in (CHANNEL, VORTEX, JAM, BOHAI, BOHAI_WINTER, LANDFAST)
}
"""The scenarios by name, in the order ``floedem scenarios`` lists them."""

__all__ = [
    "SCENARIOS",
    "Scenario",
    "ScenarioSpec",
    "bohai",
    "bohai_winter",
    "channel",
    "jam",
    "landfast",
    "vortex",
]
