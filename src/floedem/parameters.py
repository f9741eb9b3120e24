"""Physical parameters of the model, with the defaults of Li et al. (2014), Table 1.

Units are SI throughout: metres, seconds, kilograms, pascals, degrees for angles.

Each physical process has its own settings object (ice, contact, plasticity, drag), validated
on construction: a bad value raises :class:`pydantic.ValidationError` naming the field and the
allowed range. :func:`kernel_constants` packs the resolved values into the flat tuple that the
compiled kernels read.
"""

from __future__ import annotations

import enum
import math
import typing
from typing import Literal, NamedTuple

from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator

ICE_DENSITY = 917.0
"""Ice density rho_i (kg/m^3), Table 1."""
MIN_ICE_DENSITY = 100.0
"""Lowest ice density accepted (kg/m^3): far below any ice, far above where the masses and
stiffness rates of Eq. (10) stop being representable."""


MAX_SALINITY = 45.0
"""Highest salinity accepted, of sea water or of ice (g/kg): above the saltiest open sea (the Red
Sea, about 41), and the end of the range the freezing-point formula is fitted over."""
MAX_STRENGTH_RATIO = 10.0
"""Highest bond strength ratio accepted (sigma_t / sigma_f, tau / sigma_f): measured ratios of
sea ice lie between about 0.3 and 2 (Timco & Weeks 2010)."""


class Settings(BaseModel):
    """Base of every settings model: unknown keys are errors, values are validated on
    construction, instances are frozen."""

    model_config = ConfigDict(
        extra="forbid", frozen=True, validate_default=True, allow_inf_nan=False
    )

    @field_validator("*", mode="before")
    @classmethod
    def _no_bool_for_numbers(cls, value: object, info: ValidationInfo) -> object:
        """true/false is not a number: pydantic would read it as 1 or 0."""
        field = cls.model_fields[info.field_name]
        if isinstance(value, bool) and not _takes_bool(field.annotation):
            raise ValueError(f"{str(value).lower()} is a true/false flag; this key takes a value")
        return value


def _takes_bool(annotation: object) -> bool:
    """Whether a field's type admits a bool (bool itself, or a union or list holding one)."""
    if annotation is bool:
        return True
    return any(_takes_bool(arg) for arg in typing.get_args(annotation))


class IceParameters(Settings):
    """Densities and gravity (Table 1; the air density is not in the paper)."""

    ice_density: float = Field(
        ICE_DENSITY,
        ge=MIN_ICE_DENSITY,
        description="Ice density rho_i (kg/m^3); sea ice is about 840-940.",
    )
    water_density: float = Field(1017.0, gt=0, description="Sea-water density rho_w (kg/m^3).")
    air_density: float = Field(1.3, gt=0, description="Air density rho_a (kg/m^3); ours.")
    gravity: float = Field(9.81, gt=0, description="Gravitational acceleration g (m/s^2).")
    max_concentration: float = Field(
        1.0, gt=0, le=1, description="Largest concentration N_max a particle can reach (-)."
    )

    @field_validator("water_density")
    @classmethod
    def _ice_floats(cls, value: float, info) -> float:
        ice = info.data.get("ice_density")
        if ice is not None and value <= ice:
            raise ValueError(
                f"water_density must exceed ice_density ({ice} kg/m^3) for ice to float"
            )
        return value


class ContactParameters(Settings):
    """Viscous-elastic contact with a Mohr-Coulomb friction limit, Eqs. (4)-(8)."""

    elastic_modulus: float = Field(1.0e7, gt=0, description="Young's modulus E (Pa), Eq. (5).")
    stiffness_exponent: float = Field(
        15.0, ge=0, description="Exponent j of the concentration factor (N/N_max)^j, Eq. (5)."
    )
    restitution: float = Field(
        0.5, gt=0, le=1, description="Normal restitution coefficient e (-), Eq. (7); ours."
    )
    friction_coefficient: float = Field(
        0.5, ge=0, description="Coulomb friction coefficient mu (-), Eq. (8)."
    )
    wall_friction_coefficient: float | None = Field(
        None,
        ge=0,
        description="Coulomb friction coefficient at walls (-); None: the same as between "
        "particles (ours: the paper gives one mu).",
    )
    tangential_stiffness_ratio: float = Field(
        1.0, ge=0, description="alpha = K_s / K_n (-), Eq. (8)."
    )
    tangential_damping_ratio: float = Field(0.0, ge=0, description="beta = C_s / C_n (-), Eq. (8).")
    no_tension: bool = Field(
        True, description="Clamp the normal force at zero so that contacts never attract."
    )
    rotation: bool = Field(
        True,
        description="Let particles spin under contact torques (ours; the paper has no rotation).",
    )


PLASTICITY_READINGS = {
    # reading: (contact length, overlap split, merge ratio)
    "continuum": ("width", "strength", 0.5),
    "paper-literal": ("mean-diameter", "equal", 0.0),
}
"""The two readings of Sec. 2.3 and the choices each makes (docs/model.md, Sec. 4)."""


class ContactLength(enum.IntEnum):
    """The contact length D~ of Eq. (3) (docs/model.md, Sec. 4.1), as the kernels read it."""

    MEAN_DIAMETER = 0
    WIDTH = 1
    FACET = 2
    CELL = 3


LENGTH_MEAN_DIAMETER = int(ContactLength.MEAN_DIAMETER)
LENGTH_WIDTH = int(ContactLength.WIDTH)
LENGTH_FACET = int(ContactLength.FACET)
LENGTH_CELL = int(ContactLength.CELL)
CONTACT_LENGTH_MODES = {
    "cell": LENGTH_CELL,
    "mean-diameter": LENGTH_MEAN_DIAMETER,
    "width": LENGTH_WIDTH,
    "facet": LENGTH_FACET,
}
"""Codes of the contact-length readings, as the kernels read them."""


class PlasticityParameters(Settings):
    """Plastic limit of the normal force and particle deformation, Eqs. (3), (9), Sec. 2.3.

    ``reading`` picks a whole reading of the paper's ridging; each of its three choices can be
    overridden on its own (for comparisons): ``contact_length``, ``overlap_split`` and
    ``merge_ratio``, which default to the reading's.
    """

    enabled: bool = Field(True, description="Cap F_n at F_p and deform particles (Sec. 2.3).")
    friction_angle: float = Field(
        46.0, ge=0, lt=90, description="Internal friction angle phi of the ice (degrees), Eq. (9)."
    )
    reading: Literal["continuum", "paper-literal"] = Field(
        "continuum",
        description="Reading of Sec. 2.3: 'continuum' (ours: contact length from the "
        "undeformed widths, the weaker side yields, crushed particles merge) or "
        "'paper-literal' (mean diameter, half the plastic overlap to each side, no merging).",
    )
    contact_length: Literal["cell", "facet", "width", "mean-diameter"] | None = Field(
        None,
        description="Contact length D~ of Eq. (3): 'cell' (the edge the two particles' "
        "power cells share, the wall line inside the particle's cell at a wall, at most the "
        "smaller undeformed width W), 'facet' (with n > 2 contacts, the side "
        "min(W, D tan(pi/n)) of the n-gon about the particle, else W; the smaller of the "
        "pair's), 'width' (the smaller undeformed width W of the pair, the particle's own "
        "at a wall) or 'mean-diameter' (the pair's mean current D, the particle's own D at a "
        "wall); None: the reading's.",
    )
    overlap_split: Literal["strength", "equal"] | None = Field(
        None,
        description="How a pair shares the plastic overlap: 'strength' (each side in inverse "
        "proportion to its own plastic limit, so the weaker yields more) or 'equal' (half "
        "each); None: the reading's.",
    )
    merge_ratio: float | None = Field(
        None,
        ge=0,
        lt=1,
        description="A yielding particle smaller than this fraction of its partner's diameter "
        "is crushed into it (mass and momentum kept); 0: never; None: the reading's.",
    )

    def resolved(self) -> tuple[str, str, float]:
        """(contact length, overlap split, merge ratio) after applying the reading."""
        length, split, ratio = PLASTICITY_READINGS[self.reading]
        return (
            self.contact_length or length,
            self.overlap_split or split,
            ratio if self.merge_ratio is None else self.merge_ratio,
        )


class DragParameters(Settings):
    """Quadratic air and water drag relative to the ice, Eq. (1)."""

    air_drag_coefficient: float = Field(0.015, ge=0, description="C_a (-), Table 1.")
    water_drag_coefficient: float = Field(0.0045, ge=0, description="C_w (-), Table 1.")
    drag_area: Literal["particle", "floes"] = Field(
        "particle",
        description="Area the stresses act on: the whole particle (the paper's) or the area "
        "covered by floes, N times that (CICE's).",
    )


class ThermodynamicsParameters(Settings):
    """Column thermodynamics: zero-layer ice and snow (Semtner 1976), bulk fluxes (Parkinson &
    Washington 1979), ocean heat (McPhee 1992), new ice in open water (Hibler 1979); docs/model.md,
    Sec. 12. None of these is in the paper, which names thermodynamics as future work."""

    ice_conductivity: float = Field(2.03, gt=0, description="k_i (W m^-1 K^-1), Untersteiner.")
    snow_conductivity: float = Field(0.31, gt=0, description="k_s (W m^-1 K^-1), Maykut.")
    latent_heat_fusion: float = Field(3.34e5, gt=0, description="L_f of ice (J/kg).")
    latent_heat_sublimation: float = Field(2.834e6, gt=0, description="L_s (J/kg), over ice.")
    latent_heat_vaporisation: float = Field(2.501e6, gt=0, description="L_v (J/kg), over water.")
    snow_density: float = Field(330.0, gt=0, description="rho_s (kg/m^3).")
    ice_albedo: float = Field(0.64, ge=0, le=1, description="Bare ice albedo (Semtner 1976).")
    snow_albedo: float = Field(0.75, ge=0, le=1, description="Snow albedo (Semtner 1976).")
    water_albedo: float = Field(0.06, ge=0, le=1, description="Open-water albedo.")
    emissivity: float = Field(0.97, gt=0, le=1, description="Longwave emissivity (-).")
    sensible_coefficient: float = Field(
        1.75e-3, ge=0, description="Bulk transfer coefficient C_H of sensible heat (-)."
    )
    latent_coefficient: float = Field(
        1.75e-3, ge=0, description="Bulk transfer coefficient C_E of latent heat (-)."
    )
    air_heat_capacity: float = Field(1004.0, gt=0, description="c_p of air (J kg^-1 K^-1).")
    water_heat_capacity: float = Field(3990.0, gt=0, description="c_w (J kg^-1 K^-1).")
    ocean_transfer_coefficient: float = Field(
        0.006, ge=0, description="Heat transfer coefficient c_h under the ice (McPhee 1992)."
    )
    minimum_friction_velocity: float = Field(
        5.0e-4, ge=0, description="Floor of the friction velocity u* under the ice (m/s)."
    )
    collection_thickness: float = Field(
        0.1,
        gt=0,
        description="Thickness h_0 (m) at which new ice in open water spreads "
        "(Hibler 1979 used 0.5 m for the Arctic; ours for thin seasonal ice).",
    )
    removal_thickness: float = Field(
        0.005,
        ge=0,
        description="A particle whose ice per disk area N h falls below this (m) "
        "has melted: it is removed, its remaining ice booked as removed (ice_removed).",
    )
    minimum_wind_speed: float = Field(
        0.5,
        ge=0,
        description="Floor of the wind speed in the bulk fluxes (m/s): free "
        "convection keeps some exchange in calm air.",
    )


class BondParameters(Settings):
    """Bonds of refrozen ice between particles and to coasts (a parallel bond after Potyondy &
    Cundall 2004, with sea-ice strength); docs/model.md, Sec. 13. Not in the paper, which names
    refreezing and break-up as future work; every default here is ours, with its source. Where
    and when bonds form is the ``[refreezing]`` section's (:mod:`floedem.refreezing`)."""

    elastic_modulus: float | None = Field(
        None,
        gt=0,
        description="E of the bond (Pa); None: the contact's E (Eq. 5), the cover's effective "
        "modulus at particle scale. Either way times (N/N_max)^j of Eq. (5) at the pair's "
        "mean N, so that a bond is no stiffer than a contact.",
    )
    poisson_ratio: float = Field(
        0.3, ge=0, lt=0.5, description="nu of ice (-): the bond's G = E / (2 (1 + nu))."
    )
    width_fraction: float = Field(
        1.0, gt=0, le=1, description="Bond width w over the smaller diameter (-), lambda."
    )
    salinity: float = Field(
        5.0, ge=0, le=MAX_SALINITY, description="Bulk salinity of the bond's ice (ppt)."
    )
    ice_temperature: float = Field(
        -5.0,
        lt=-0.5,
        ge=-22.9,
        description="Mean temperature of the bond's ice (deg C) for its brine volume "
        "(Frankenstein & Garner 1967, valid -22.9 to -0.5).",
    )
    flexural_strength: float | None = Field(
        None,
        gt=0,
        description="sigma_f at the reference size (Pa); None: Timco & O'Brien (1994) from "
        "the brine volume (0.46 MPa at the defaults).",
    )
    tensile_strength_ratio: float = Field(
        1.0,
        gt=0,
        le=MAX_STRENGTH_RATIO,
        description="sigma_t / sigma_f (-); ours: both are a few hundred kPa.",
    )
    shear_strength_ratio: float = Field(
        1.0, gt=0, le=MAX_STRENGTH_RATIO, description="tau / sigma_f (-); ours."
    )
    strength_reference_length: float = Field(
        1.0, gt=0, description="Size (m) at which the strengths above hold (laboratory beams)."
    )
    strength_scale_exponent: float = Field(
        0.5,
        ge=0,
        le=1,
        description="Size effect: a bond of width w has strength sigma (w / reference)^-exponent "
        "(1/2: linear elastic fracture mechanics, Dempsey et al. 1999); 0: none.",
    )
    damping_ratio: float | None = Field(
        None,
        ge=0,
        description="Bond damping ratio (-); None: the contacts' zeta of Eq. (7).",
    )
    ridging_breaks: bool = Field(
        True,
        description="A bonded pair in contact breaks when either particle yields (ridges) "
        "in that step; false: only the strengths break it.",
    )


class ModelParameters(Settings):
    """All physical parameters of the model, one settings object per process."""

    ice: IceParameters = Field(default_factory=IceParameters)
    contact: ContactParameters = Field(default_factory=ContactParameters)
    plasticity: PlasticityParameters = Field(default_factory=PlasticityParameters)
    drag: DragParameters = Field(default_factory=DragParameters)
    bonds: BondParameters = Field(default_factory=BondParameters)


def damping_ratio(restitution: float) -> float:
    """Dimensionless normal damping zeta_n from the restitution coefficient, Eq. (7)."""
    log_e = math.log(restitution)
    return -log_e / math.sqrt(math.pi**2 + log_e**2)


def passive_pressure_coefficient(friction_angle_degrees: float) -> float:
    """K_p = tan^2(pi/4 + phi/2), the Mohr-Coulomb factor of Eq. (9)."""
    return math.tan(math.pi / 4 + math.radians(friction_angle_degrees) / 2) ** 2


def buoyant_weight_factor(ice: IceParameters) -> float:
    """gamma_e = (1 - rho_i/rho_w) rho_i g / 2 (N/m^3), the weight factor of Eq. (9)."""
    return (1.0 - ice.ice_density / ice.water_density) * ice.ice_density * ice.gravity / 2.0


def plastic_stress_factor(parameters: ModelParameters) -> float:
    """K_p gamma_e (N/m^3), so that sigma_p = K_p gamma_e h (N/N_max)^j, Eq. (9)."""
    return passive_pressure_coefficient(
        parameters.plasticity.friction_angle
    ) * buoyant_weight_factor(parameters.ice)


class KernelConstants(NamedTuple):
    """Flat, resolved constants read by the compiled kernels (SI units)."""

    elastic_modulus: float
    stiffness_exponent: float
    max_concentration: float
    damping_ratio: float
    friction_coefficient: float
    wall_friction_coefficient: float
    tangential_stiffness_ratio: float
    tangential_damping_ratio: float
    no_tension: bool
    rotation: bool
    plastic: bool
    plastic_stress_factor: float  # K_p * gamma_e (N/m^3): sigma_p = factor * h * (N/N_max)^j
    length_mode: int  # contact length: LENGTH_MEAN_DIAMETER, LENGTH_WIDTH or LENGTH_FACET
    split_by_strength: bool  # plastic overlap shared by strength (else half each)
    merge_ratio: float  # crush a yielding particle below this fraction of its partner's D
    ice_density: float
    gravity: float
    air_drag: float  # rho_a * C_a (kg/m^3)
    water_drag: float  # rho_w * C_w (kg/m^3)
    drag_on_floes: bool
    bond_modulus: float  # E of bonds (Pa)
    bond_shear_modulus: float  # G of bonds (Pa)
    bond_damping_ratio: float
    bond_tensile_strength: float  # at the reference size (Pa)
    bond_flexural_strength: float
    bond_shear_strength: float
    bond_reference_length: float  # m
    bond_scale_exponent: float
    bond_ridging_breaks: bool


def bond_flexural_strength(bonds: BondParameters) -> float:
    """sigma_f of the bonds at the reference size (Pa): as given, or Timco & O'Brien (1994)."""
    from floedem.physics.bonds import brine_volume_fraction, flexural_strength

    if bonds.flexural_strength is not None:
        return bonds.flexural_strength
    return float(flexural_strength(brine_volume_fraction(bonds.salinity, bonds.ice_temperature)))


def kernel_constants(parameters: ModelParameters) -> KernelConstants:
    """Resolve a :class:`ModelParameters` into the constants the kernels use."""
    p = parameters
    length, split, ratio = p.plasticity.resolved()
    b = p.bonds
    bond_modulus = p.contact.elastic_modulus if b.elastic_modulus is None else b.elastic_modulus
    flexural = bond_flexural_strength(b)
    return KernelConstants(
        elastic_modulus=p.contact.elastic_modulus,
        stiffness_exponent=p.contact.stiffness_exponent,
        max_concentration=p.ice.max_concentration,
        damping_ratio=damping_ratio(p.contact.restitution),
        friction_coefficient=p.contact.friction_coefficient,
        wall_friction_coefficient=p.contact.friction_coefficient
        if p.contact.wall_friction_coefficient is None
        else p.contact.wall_friction_coefficient,
        tangential_stiffness_ratio=p.contact.tangential_stiffness_ratio,
        tangential_damping_ratio=p.contact.tangential_damping_ratio,
        no_tension=p.contact.no_tension,
        rotation=p.contact.rotation,
        plastic=p.plasticity.enabled,
        plastic_stress_factor=plastic_stress_factor(p),
        length_mode=CONTACT_LENGTH_MODES[length],
        split_by_strength=split == "strength",
        merge_ratio=ratio,
        ice_density=p.ice.ice_density,
        gravity=p.ice.gravity,
        air_drag=p.ice.air_density * p.drag.air_drag_coefficient,
        water_drag=p.ice.water_density * p.drag.water_drag_coefficient,
        drag_on_floes=p.drag.drag_area == "floes",
        bond_modulus=bond_modulus,
        bond_shear_modulus=bond_modulus / (2.0 * (1.0 + b.poisson_ratio)),
        bond_damping_ratio=damping_ratio(p.contact.restitution)
        if b.damping_ratio is None
        else b.damping_ratio,
        bond_tensile_strength=b.tensile_strength_ratio * flexural,
        bond_flexural_strength=flexural,
        bond_shear_strength=b.shear_strength_ratio * flexural,
        bond_reference_length=b.strength_reference_length,
        bond_scale_exponent=b.strength_scale_exponent,
        bond_ridging_breaks=b.ridging_breaks,
    )
