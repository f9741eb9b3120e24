"""Column thermodynamics against theory and independent solves: Stefan's law, the surface
balance solved by scipy, a known heat melting a known mass, Hibler's open-water growth, snow
insulation, and the mass and heat budgets to round-off."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from floedem.forcing.atmosphere import Atmosphere
from floedem.forcing.fields import UniformField
from floedem.model import Model
from floedem.parameters import ThermodynamicsParameters
from floedem.physics.thermo import freezing_point, surface_temperature
from floedem.simulation import Simulation, TimeInterval
from floedem.state import ParticleState
from floedem.thermodynamics import BUDGET_TERMS, Thermodynamics

SIGMA = 5.670374419e-8
RHO_I = 917.0
P = ThermodynamicsParameters()
T0 = 273.15
HOUR = 3600.0
DAY = 86400.0


def one_particle(h=0.1, n=1.0, d=1000.0, **model):
    state = ParticleState.from_floes(np.array([[0.0, 0.0]]), d, n, h, RHO_I)
    return Model(state, **model)


def stepped(thermo, model, hours, dt=HOUR):
    for k in range(hours):
        thermo.step(model, k * dt, dt)
    return model.state


def q_sat(t, p, over_ice=True):
    """Independent: specific humidity at saturation (WMO Magnus forms)."""
    c = t - T0
    a, b = (22.46, 272.62) if over_ice else (17.62, 243.12)
    e = 611.2 * math.exp(a * c / (b + c))
    return 0.622 * e / (p - 0.378 * e)


def f_atm(ts, albedo, sw, lw, ta, qa, wind, p=101325.0, latent_heat=P.latent_heat_sublimation,
          over_ice=True, prm=P):  # fmt: skip
    """Independent: net heat into a surface at ts from the atmosphere (W/m^2)."""
    bulk = 1.3 * wind
    return (
        (1 - albedo) * sw + prm.emissivity * lw - prm.emissivity * SIGMA * ts**4
        + bulk * prm.air_heat_capacity * prm.sensible_coefficient * (ta - ts)
        + bulk * latent_heat * prm.latent_coefficient * (qa - q_sat(ts, p, over_ice))
    )  # fmt: skip


# ------------------------------------------------------------------------------ the balance --
@pytest.mark.parametrize("ta", [233.15, 253.15, 263.15, 270.15])
@pytest.mark.parametrize("wind", [1.0, 8.0, 20.0])
@pytest.mark.parametrize("h", [0.05, 0.5, 2.0])
def test_surface_temperature_matches_an_independent_root(ta, wind, h) -> None:
    tb, hs = freezing_point(32.0), 0.0
    sw, lw, qa = 50.0, 0.75 * SIGMA * ta**4, 0.8 * q_sat(ta, 101325.0)

    def balance(ts):
        return f_atm(ts, P.ice_albedo, sw, lw, ta, qa, wind) + P.ice_conductivity * (tb - ts) / h

    expected = brentq(balance, 150.0, T0, xtol=1e-12)
    ts, excess = surface_temperature(
        tb, h, hs, P.ice_conductivity, P.snow_conductivity, P.ice_albedo, P.emissivity, sw, lw,
        ta, qa, wind, 101325.0, 1.3, P.sensible_coefficient, P.latent_coefficient,
        P.air_heat_capacity, P.latent_heat_sublimation, T0, ta,
    )  # fmt: skip
    assert excess == 0.0
    assert abs(ts - expected) < 1e-6


def test_a_warm_surface_is_held_at_melting_with_the_excess() -> None:
    ta, sw, lw, qa, wind, h = 278.15, 300.0, 320.0, 0.005, 5.0, 0.5
    tb = freezing_point(32.0)
    ts, excess = surface_temperature(
        tb, h, 0.0, P.ice_conductivity, P.snow_conductivity, P.ice_albedo, P.emissivity, sw, lw,
        ta, qa, wind, 101325.0, 1.3, P.sensible_coefficient, P.latent_coefficient,
        P.air_heat_capacity, P.latent_heat_sublimation, T0, 260.0,
    )  # fmt: skip
    assert ts == T0
    expected = f_atm(T0, P.ice_albedo, sw, lw, ta, qa, wind) + P.ice_conductivity * (tb - T0) / h
    assert excess == pytest.approx(expected, rel=1e-12) and excess > 0


# --------------------------------------------------------------------------- Stefan's law --
def fixed_surface(ta: float) -> tuple[Atmosphere, ThermodynamicsParameters]:
    """An atmosphere that holds the surface at ta: longwave in balance at ta, no sun, no
    latent heat, and a sensible exchange so strong that the surface sits at the air's
    temperature (within 0.01 K for 1 m of ice)."""
    prm = ThermodynamicsParameters(sensible_coefficient=50.0, latent_coefficient=0.0)
    atmosphere = Atmosphere(
        air_temperature=ta, shortwave=0.0, longwave=SIGMA * ta**4, specific_humidity=0.001
    )
    return atmosphere, prm


def test_stefans_law_for_30_days_at_a_fixed_surface_temperature() -> None:
    """h^2 = h0^2 + 2 k_i (T_b - T_s) t / (rho_i L) within 1% after 30 days (hourly steps)."""
    ta, h0 = 253.15, 0.1
    atmosphere, prm = fixed_surface(ta)
    model = one_particle(h=h0, wind=UniformField(10.0, 0.0))
    thermo = Thermodynamics(atmosphere, prm)
    thermo.start_budget(model)
    stepped(thermo, model, 30 * 24)
    tb = freezing_point(32.0)
    t = 30 * DAY
    expected = math.sqrt(h0**2 + 2 * prm.ice_conductivity * (tb - ta) * t / (RHO_I * 3.34e5))
    assert model.state.thickness[0] == pytest.approx(expected, rel=0.01)
    assert abs(model.state.surface_temperature[0] - ta) < 0.02
    assert abs(thermo.mass_error(model)) < 1e-12 * model.total_mass()
    assert abs(thermo.heat_error()) < 1e-9 * 3.34e5 * thermo.budget.as_dict()["grown"]


def test_stefans_law_through_a_simulation() -> None:
    """The same, attached to a Simulation (dynamics and thermodynamics split hourly), 5 days."""
    ta, h0 = 248.15, 0.2
    atmosphere, prm = fixed_surface(ta)
    model = one_particle(h=h0, wind=UniformField(10.0, 0.0))
    thermo = Thermodynamics(atmosphere, prm)
    sim = Simulation(model, stop_time=5 * DAY)
    sim.add_operation(thermo, TimeInterval(HOUR))
    sim.run()
    tb = freezing_point(32.0)
    expected = math.sqrt(h0**2 + 2 * prm.ice_conductivity * (tb - ta) * 5 * DAY / (RHO_I * 3.34e5))
    assert model.state.thickness[0] == pytest.approx(expected, rel=0.01)
    assert thermo.last_time == 5 * DAY
    assert abs(thermo.mass_error(model)) < 1e-12 * model.total_mass()


# ------------------------------------------------------------------------------ melting --
def test_a_known_heat_melts_a_known_mass() -> None:
    """Warm air and sun over 1 m ice on a mixed layer 1 K above freezing, the ice at rest on a
    0.2 m/s current: the ice lost is the heat F_atm(0 C) + F_w into it over L, computed
    independently, and the surface sits at melting."""
    ta, sw, lw, qa, wind = 278.15, 250.0, 310.0, 0.004, 6.0
    tf = freezing_point(32.0)
    atmosphere = Atmosphere(air_temperature=ta, shortwave=sw, longwave=lw,
                            specific_humidity=qa, water_temperature=tf + 1.0)  # fmt: skip
    model = one_particle(h=1.0, n=0.9, wind=UniformField(wind, 0.0),
                         current=UniformField(0.2, 0.0))  # fmt: skip
    thermo = Thermodynamics(atmosphere)
    thermo.start_budget(model)
    m0 = model.total_mass()
    thermo.step(model, 0.0, HOUR)
    u_star = max(math.sqrt(0.0045) * 0.2, P.minimum_friction_velocity)
    f_w = 1017.0 * P.water_heat_capacity * P.ocean_transfer_coefficient * u_star * 1.0
    ice_area = 0.9 * math.pi / 4 * 1000.0**2
    heat = (f_atm(T0, P.ice_albedo, sw, lw, ta, qa, wind) + f_w) * ice_area * HOUR
    assert heat > 0
    assert m0 - model.total_mass() == pytest.approx(heat / P.latent_heat_fusion, rel=1e-9)
    assert model.state.surface_temperature[0] == T0
    assert model.state.concentration[0] == 0.9  # warm open water: its heat goes to the ocean
    assert abs(thermo.heat_error()) < 1e-9 * heat


def test_ice_that_melts_away_is_removed_and_booked() -> None:
    atmosphere = Atmosphere(air_temperature=283.15, shortwave=600.0, longwave=330.0,
                            specific_humidity=0.007, water_temperature=275.0)  # fmt: skip
    model = one_particle(h=0.02, n=0.5, wind=UniformField(8.0, 0.0))
    thermo = Thermodynamics(atmosphere)
    thermo.start_budget(model)
    m0 = model.total_mass()
    stepped(thermo, model, 48)
    b = thermo.budget.as_dict()
    assert not model.state.active[0] and model.total_mass() == 0.0
    assert b["melted"] + b["removed"] == pytest.approx(m0, rel=1e-12)
    assert abs(thermo.mass_error(model)) < 1e-12 * m0
    assert abs(thermo.heat_error()) < 1e-9 * P.latent_heat_fusion * m0


# -------------------------------------------------------------------------- open water --
def test_open_water_freezing_raises_n_at_hiblers_rate() -> None:
    """dN/dt = -Q (1 - N) / (rho_i L h_0), Q the heat into open water at freezing (computed
    independently), for one 10-minute step; the mass grows by -Q (1 - N) A dt / L."""
    ta, lw, qa, wind, n = 258.15, 200.0, 0.0008, 7.0, 0.6
    tf = freezing_point(32.0)
    atmosphere = Atmosphere(air_temperature=ta, shortwave=0.0, longwave=lw, specific_humidity=qa)
    model = one_particle(h=0.3, n=n, wind=UniformField(wind, 0.0))
    thermo = Thermodynamics(atmosphere)
    thermo.start_budget(model)
    dt = 600.0
    area = math.pi / 4 * 1000.0**2
    m_floes = model.total_mass()
    budget = thermo.step(model, 0.0, dt)
    q = f_atm(tf, P.water_albedo, 0.0, lw, ta, qa, wind, latent_heat=P.latent_heat_vaporisation,
              over_ice=False)  # fmt: skip
    assert q < 0
    expected_n = n - q * (1 - n) * dt / (RHO_I * P.latent_heat_fusion * P.collection_thickness)
    assert model.state.concentration[0] == pytest.approx(expected_n, rel=1e-12)
    open_growth = -q * (1 - n) * area * dt / P.latent_heat_fusion
    basal = budget[0, BUDGET_TERMS.index("grown")] - open_growth
    assert basal > 0  # the floes grew too, from below
    assert model.total_mass() == pytest.approx(m_floes + basal + open_growth, rel=1e-12)


def test_concentration_stops_at_n_max_and_the_rest_thickens_the_floes() -> None:
    """Hibler's growth approaches N = 1 only exponentially; with a thin collection thickness
    one hourly step would pass it: N stops at N_max and the rest of the new ice thickens the
    floes, the mass kept."""
    atmosphere = Atmosphere(air_temperature=238.15, shortwave=0.0, longwave=150.0,
                            specific_humidity=0.0002)  # fmt: skip
    model = one_particle(h=0.2, n=0.9, wind=UniformField(15.0, 0.0))
    thermo = Thermodynamics(atmosphere, ThermodynamicsParameters(collection_thickness=0.001))
    thermo.start_budget(model)
    stepped(thermo, model, 24)
    assert model.state.concentration[0] == 1.0
    s = model.state
    assert s.mass[0] == pytest.approx(RHO_I * s.thickness[0] * math.pi / 4 * 1000.0**2, rel=1e-12)
    assert abs(thermo.mass_error(model)) < 1e-12 * model.total_mass()
    assert abs(thermo.heat_error()) < 1e-9 * P.latent_heat_fusion * thermo.budget.as_dict()["grown"]


# ---------------------------------------------------------------------------------- snow --
def test_snow_of_h_ks_over_ki_halves_the_growth() -> None:
    """At a fixed surface temperature, growth ~ 1 / (h/k_i + h_s/k_s): a snow depth of
    h k_s / k_i doubles the resistance and halves the growth."""
    ta, h = 253.15, 0.4
    atmosphere, prm = fixed_surface(ta)
    rates = []
    for snow in (0.0, h * prm.snow_conductivity / prm.ice_conductivity):
        model = one_particle(h=h, wind=UniformField(10.0, 0.0))
        model.state.snow_depth[:] = snow
        thermo = Thermodynamics(atmosphere, prm)
        thermo.start_budget(model)
        thermo.step(model, 0.0, 600.0)
        rates.append(thermo.rates[0, 0])
    assert rates[1] == pytest.approx(rates[0] / 2, rel=0.005)


def test_snowfall_accumulates_and_melts_first() -> None:
    snowfall = 1e-4  # kg m^-2 s^-1 water equivalent: 8.6 mm/day
    cold = Atmosphere(air_temperature=258.15, shortwave=0.0, longwave=200.0,
                      specific_humidity=0.001, snowfall=snowfall)  # fmt: skip
    model = one_particle(h=0.5, wind=UniformField(5.0, 0.0))
    thermo = Thermodynamics(cold)
    thermo.start_budget(model)
    stepped(thermo, model, 24)
    expected = snowfall * DAY / P.snow_density
    assert model.state.snow_depth[0] == pytest.approx(expected, rel=1e-9)
    warm = Thermodynamics(Atmosphere(air_temperature=278.15, shortwave=300.0, longwave=320.0,
                                     specific_humidity=0.005))  # fmt: skip
    warm.start_budget(model)
    warm.step(model, 0.0, 600.0)
    b = warm.budget.as_dict()
    assert b["snow_melted"] > 0 and 0 < model.state.snow_depth[0] < expected
    assert warm.rates[0, 1] == 0.0  # no ice melts from the top while snow remains on it
    assert abs(warm.heat_error()) < 1e-9 * P.latent_heat_fusion * b["snow_melted"]


def test_bad_atmosphere_values_name_the_quantity() -> None:
    from floedem.errors import InputError

    with pytest.raises(InputError, match=r"air_temperature: -10.*kelvin"):
        Atmosphere(air_temperature=-10.0, shortwave=0.0, longwave=200.0, dew_point=250.0)
    with pytest.raises(InputError, match=r"dew_point.*or as specific_humidity"):
        Atmosphere(air_temperature=250.0, shortwave=0.0, longwave=200.0)
    bad = Atmosphere(air_temperature=lambda x, y, t: np.where(x > 0, 250.0, np.nan),
                     shortwave=0.0, longwave=200.0, dew_point=245.0)  # fmt: skip
    with pytest.raises(InputError, match=r"air_temperature: NaN at t = 0 s, particle 0"):
        bad.sample(np.array([-1.0]), np.array([0.0]), 0.0)


# ----------------------------------------------------------------------------- freeze-up --
def test_freeze_up_in_an_empty_box_forms_ice_of_the_heat_lost() -> None:
    """A 20 km box of open water with one small floe in a corner, cold air: after one step each
    open cell holds -Q s^2 dt / L (Q computed apart); later, particles of diameter s form in
    the open cells, and the ice formed plus the ice still pending equals the heat lost over L;
    the budget closes with the new particles in it."""
    from shapely.geometry import box

    from floedem.boundaries import Walls
    from floedem.thermodynamics import FreezeUp

    ta, lw, qa, wind, s = 248.15, 170.0, 0.0004, 10.0, 2000.0
    tf = freezing_point(32.0)
    atmosphere = Atmosphere(air_temperature=ta, shortwave=0.0, longwave=lw, specific_humidity=qa)
    model = one_particle(h=0.3, n=1.0, d=500.0, walls=Walls.box(0, 0, 20e3, 20e3),
                         wind=UniformField(wind, 0.0))  # fmt: skip
    model.state.position[0] = (600.0, 600.0)
    model.rebuild()
    freeze = FreezeUp(box(0, 0, 20e3, 20e3), s, concentration=0.5)
    assert len(freeze.centres) == 100
    thermo = Thermodynamics(atmosphere, freeze_up=freeze)
    thermo.reserve(model)
    assert model.state.size == 101 and not model.state.active[1:].any()
    thermo.start_budget(model)
    thermo.step(model, 0.0, HOUR)
    q = f_atm(tf, P.water_albedo, 0.0, lw, ta, qa, wind, latent_heat=P.latent_heat_vaporisation,
              over_ice=False)  # fmt: skip
    per_cell = -q * s * s * HOUR / P.latent_heat_fusion
    open_now = freeze.pending > 0
    assert open_now.sum() == 99  # all but the cell of the floe
    np.testing.assert_allclose(freeze.pending[open_now], per_cell, rtol=1e-12)
    stepped(thermo, model, 47)
    st = model.state
    formed = st.active[1:].sum()
    assert formed > 50
    new_mass = st.mass[1:][st.active[1:]]
    assert (new_mass >= RHO_I * 0.1 * 0.5 * math.pi / 4 * s * s).all()  # formed, then grew
    assert (st.diameter[1:][st.active[1:]] == s).all()
    assert abs(thermo.mass_error(model)) < 1e-12 * model.total_mass()
    assert abs(thermo.heat_error()) < 1e-9 * P.latent_heat_fusion * thermo.budget.as_dict()["grown"]
    # formed particles touch no other particle and no wall
    from floedem.safety import check_initial_overlaps

    check_initial_overlaps(model)


# ------------------------------------------------------------- Thorndike's toy model --
YEAR = 365.25 * DAY


def thorndike_equilibrium(a, b, f_winter, f_summer, k=P.ice_conductivity, lf=3.34e5):
    """Thorndike (1992): outgoing longwave A + B T (T in C), six months of winter with absorbed
    flux F_w and T < 0 (growth rho L dh/dt = k (A - F_w) / (k + B h)), six months of summer at
    0 C (top melt rho L dh/dt = -(F_s - A_0)). The periodic cycle melts M = (F_s - A_0) tau /
    (rho L) each summer and grows it back each winter: rho L M (k + B h_mean) = k (A - F_w) tau,
    h_mean = (h_min + h_max)/2. Returns (h_mean, M)."""
    tau = YEAR / 2
    a0 = P.emissivity * SIGMA * T0**4  # at 0 C the surface emits exactly this
    melt = (f_summer - a0) * tau / (RHO_I * lf)
    h_mean = (k * (a - f_winter) * tau / (RHO_I * lf * melt) - k) / b
    return h_mean, melt


def test_the_annual_cycle_matches_thorndikes_toy_model() -> None:
    """The zero-layer column under a two-season forcing (no sensible or latent heat, no ocean
    heat, fresh water at 0 C, full ice cover) settles to the cycle of Thorndike's toy model;
    its A + B T is the tangent of eps sigma T^4 at the mean winter surface temperature of that
    cycle (found by iterating the analytic solution), so that both describe the same balance."""
    eps, lw_winter, lw_summer, sw_summer = P.emissivity, 260.0, 300.0, 68.6
    f_w = eps * lw_winter
    f_s = (1 - P.ice_albedo) * sw_summer + eps * lw_summer
    t_ref = -10.0
    for _ in range(20):  # the tangent at the cycle's mean winter surface temperature
        b = 4 * eps * SIGMA * (T0 + t_ref) ** 3
        a = eps * SIGMA * (T0 + t_ref) ** 4 - b * t_ref
        h_mean, melt = thorndike_equilibrium(a, b, f_w, f_s)
        t_ref = (f_w - a) / (b + P.ice_conductivity / h_mean)

    def season(t):
        return (t % YEAR) >= YEAR / 2  # winter first, then summer

    atmosphere = Atmosphere(
        air_temperature=260.0, specific_humidity=0.001, salinity=0.0,
        shortwave=lambda x, y, t: np.where(season(t), sw_summer, 0.0),
        longwave=lambda x, y, t: np.where(season(t), lw_summer, lw_winter),
    )  # fmt: skip
    prm = ThermodynamicsParameters(sensible_coefficient=0.0, latent_coefficient=0.0)
    model = one_particle(h=1.0, n=1.0)
    thermo = Thermodynamics(atmosphere, prm)
    thermo.start_budget(model)
    dt = DAY  # the cycle takes decades to settle from 1 m: 30 years of daily steps
    steps = round(YEAR / dt)
    thickness = []
    for k in range(30 * steps):
        thermo.step(model, k * dt, dt)
        thickness.append(model.state.thickness[0])
    last = np.array(thickness[-steps:])
    simulated_mean = 0.5 * (last.min() + last.max())
    assert simulated_mean == pytest.approx(h_mean, rel=0.02)  # 2.246 m against 2.244 m
    assert last.max() - last.min() == pytest.approx(melt, rel=0.02)
    assert abs(thermo.heat_error()) < 1e-9 * P.latent_heat_fusion * thermo.budget.as_dict()["grown"]


def test_freeze_up_without_free_slots_gives_its_ice_to_the_nearest_particles() -> None:
    """Five slots for 100 cells: once they are used, the ice of the cells near a particle joins
    it (its N rises, mass kept) instead of piling up, while far cells keep theirs pending; the
    budget still closes."""
    from shapely.geometry import box

    from floedem.boundaries import Walls
    from floedem.thermodynamics import FreezeUp

    atmosphere = Atmosphere(air_temperature=243.15, shortwave=0.0, longwave=160.0,
                            specific_humidity=0.0003)  # fmt: skip
    model = one_particle(h=0.3, n=0.6, d=500.0, walls=Walls.box(0, 0, 20e3, 20e3),
                         wind=UniformField(10.0, 0.0))  # fmt: skip
    model.state.position[0] = (600.0, 600.0)
    model.rebuild()
    freeze = FreezeUp(box(0, 0, 20e3, 20e3), 2000.0, concentration=0.5, capacity=5)
    thermo = Thermodynamics(atmosphere, freeze_up=freeze)
    thermo.reserve(model)
    thermo.start_budget(model)
    stepped(thermo, model, 72)
    formation = RHO_I * 0.1 * 0.5 * math.pi / 4 * 2000.0**2
    assert model.state.active.sum() == 6 and freeze.refused > 0 and freeze.swept > 0
    from floedem.thermodynamics import SWEEP_REACH

    s = model.state
    a = s.active
    gap = np.hypot(*(freeze.centres[:, None, :] - s.position[a][None]).transpose(2, 0, 1))
    near = (gap - 0.5 * s.diameter[a][None]).min(axis=1) <= SWEEP_REACH * 2000.0
    assert near.any() and (~near).any()
    assert freeze.pending[near].max() < 2 * formation  # nothing piles up near the ice
    assert freeze.pending[~near].min() > 2 * formation  # far off, the ice waits
    assert abs(thermo.mass_error(model)) < 1e-12 * model.total_mass()
    area = math.pi / 4 * s.diameter[s.active] ** 2
    np.testing.assert_allclose(
        s.mass[s.active],
        RHO_I * s.thickness[s.active] * s.concentration[s.active] * area,
        rtol=1e-12,
    )


@pytest.mark.parametrize("plastic", [False, True], ids=["elastic", "plastic"])
def test_the_dynamics_sees_the_new_ice(plastic: bool) -> None:
    """Two touching particles; open water freezing raises N (and h), and the automatic time
    step T_bc/20 ~ sqrt(m / K_n) follows, m = rho h N A: elastic, K_n = E h (N/N_max)^j, so
    dt ~ N^((1 - j)/2); plastic, the bound is taken at N_max (K_n = E h), so dt ~ sqrt(N)."""
    from floedem.parameters import ModelParameters, PlasticityParameters

    pos = np.array([[0.0, 0.0], [999.0, 0.0]])
    state = ParticleState.from_floes(pos, 1000.0, 0.7, 0.2, RHO_I)
    model = Model(state, ModelParameters(plasticity=PlasticityParameters(enabled=plastic)))
    before = model.time_step_limits().automatic
    atmosphere = Atmosphere(air_temperature=243.15, shortwave=0.0, longwave=150.0,
                            specific_humidity=0.0003)  # fmt: skip
    thermo = Thermodynamics(atmosphere)
    thermo.start_budget(model)
    stepped(thermo, model, 12)
    n = model.state.concentration
    assert (n > 0.75).all() and (model.state.thickness > 0.2).all()
    after = model.time_step_limits().automatic
    j = model.parameters.contact.stiffness_exponent
    power = 0.5 if plastic else (1 - j) / 2
    assert after / before == pytest.approx((n[0] / 0.7) ** power, rel=1e-6)
