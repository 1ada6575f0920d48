"""The impedance template against its closed-form properties."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from controllers.params import ImpedanceParams, damping
from controllers.template import ImpedanceTemplate, template_state_matrices

NOMINAL = ImpedanceParams.critically_damped(base_mass=92, base_stiffness=1000, ee_mass=4, ee_stiffness=500)


def test_critical_damping_matches_paper():
    np.testing.assert_allclose(damping(92, 1000), 606.6, atol=0.1)  # the paper rounds to 610
    np.testing.assert_allclose(damping(4, 500), 89.44, atol=0.01)
    np.testing.assert_allclose(NOMINAL.ee_damping, (89.4427191,) * 3)
    with pytest.raises(ValueError, match="mass"):
        damping(-1, 10)
    np.testing.assert_allclose(damping(4, 500, 0.5), 44.72136, atol=1e-5)  # a damping ratio of 0.5


def test_steady_state_under_constant_force():
    template = ImpedanceTemplate(NOMINAL, dt=1e-3)
    force = np.array([50.0, -20.0, 10.0])
    for _ in range(20000):  # 20 s, far beyond the slowest pole
        template.step(force)
    base, ee = template.steady_state(force)
    np.testing.assert_allclose(base, force / 1000)
    np.testing.assert_allclose(ee, force / 1000 + force / 500)
    np.testing.assert_allclose(template.base_displacement, base, rtol=1e-6)
    np.testing.assert_allclose(template.ee_displacement, ee, rtol=1e-6)


def test_one_step_equals_analytic_solution():
    """One exact step equals the ODE solution over dt with the force held."""
    params = ImpedanceParams(
        base_mass=(4, 92, 184), base_stiffness=1000, base_damping=(126.5, 610, 858),
        ee_mass=(0.4, 4, 10), ee_stiffness=500, ee_damping=(29, 90, 142),
    )
    dt = 0.05
    template = ImpedanceTemplate(params, dt)
    x0 = np.random.default_rng(1).normal(size=(3, 4))
    force = np.array([50.0, -30.0, 5.0])
    template.reset(x0)
    template.step(force)
    a, b = template_state_matrices(params)
    for axis in range(3):
        sol = solve_ivp(lambda t, x: a[axis] @ x + b[axis, :, 0] * force[axis], (0, dt), x0[axis], rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(template.state[axis], sol.y[:, -1], rtol=1e-8, atol=1e-10)


def test_energy_never_grows_without_input():
    template = ImpedanceTemplate(NOMINAL, dt=1e-3)
    template.reset(np.random.default_rng(2).normal(size=(3, 4)))
    energy = [template.energy()]
    for _ in range(3000):
        template.step(np.zeros(3))
        energy.append(template.energy())
    assert np.all(np.diff(energy) <= 1e-12 * energy[0])
    assert energy[-1] < 1e-3 * energy[0]


@pytest.mark.parametrize(
    "field, value, message",
    [
        ("base_mass", -1.0, "greater than 0"),
        ("ee_stiffness", 0.0, "greater than 0"),
        ("base_damping", float("nan"), "finite"),
        ("ee_mass", (1.0, 2.0), "at least 3"),
    ],
)
def test_invalid_gains_are_rejected(field, value, message):
    good = NOMINAL.model_dump()
    with pytest.raises(ValueError, match=message) as err:
        ImpedanceParams(**(good | {field: value}))
    assert field in str(err.value)


def test_invalid_period_rejected():
    with pytest.raises(ValueError, match="dt"):
        ImpedanceTemplate(NOMINAL, dt=0.0)


@pytest.mark.parametrize("masses", [(92.0, 0.4), (46.0, 10.0)])
def test_compiled_step_equals_the_numpy_step(masses):
    """The kernel (in place, per axis block) against NumPy's products with the whole transition, over pushes."""
    base_mass, ee_mass = masses
    params = ImpedanceParams(base_mass=base_mass, base_stiffness=[1000.0, 700.0, 2000.0], ee_mass=ee_mass,
                             base_damping=[600.0, 300.0, 900.0], ee_stiffness=[500.0, 300.0, 900.0],
                             ee_damping=[20.0, 10.0, 40.0])
    reference, compiled = ImpedanceTemplate(params, 0.001), ImpedanceTemplate(params, 0.001, compiled=True)
    forces = np.random.default_rng(2).normal(scale=40.0, size=(500, 3))
    for force in forces:
        reference.step(force)
        compiled.step(force)
        np.testing.assert_allclose(compiled.state, reference.state, rtol=1e-12, atol=1e-15)
    assert np.abs(reference.state).max() > 1e-3  # the pushes moved it


@pytest.mark.parametrize("compiled", [False, True])
def test_the_bank_steps_each_member_as_a_template_alone_by_its_drive(compiled):
    """Members are bit-identical to stand-alone templates fed their drive's force; new gains keep the state; a new
    member starts at rest; `states()` is a copy at the time of the call."""
    from controllers.template import TemplateBank

    soft = ImpedanceParams.critically_damped(base_mass=92, base_stiffness=600, ee_mass=1, ee_stiffness=300)
    bank = TemplateBank(0.001, compiled)
    bank.set("commanded", NOMINAL)
    bank.set("spec_sensed", soft, drive="sensed")
    alone = {"commanded": ImpedanceTemplate(NOMINAL, 0.001, compiled),
             "spec_sensed": ImpedanceTemplate(soft, 0.001, compiled)}
    rng = np.random.default_rng(3)
    for k in range(300):
        truth, sensed = rng.normal(scale=40.0, size=3), rng.normal(scale=40.0, size=3)
        if k == 150:  # new gains mid-run: the state carries over, the spec member appears at rest
            bank.set("commanded", soft)
            alone["commanded"] = ImpedanceTemplate(soft, 0.001, compiled, alone["commanded"].state)
            bank.set("spec", soft)
            alone["spec"] = ImpedanceTemplate(soft, 0.001, compiled)
        before = bank.states()
        bank.step(truth, sensed)
        for name, template in alone.items():
            template.step(sensed if name == "spec_sensed" else truth)
            assert np.array_equal(bank[name].state, template.state), (k, name)
            assert np.array_equal(bank.states()[bank.index(name)], template.state)
        assert not np.array_equal(before, bank.states()[: len(before)])  # a copy, not a view
    assert [bank.index(n) for n in ("commanded", "spec_sensed", "spec")] == [0, 1, 2]
    bank.reset()
    assert not bank.states().any()
    with pytest.raises(ValueError, match="drive"):
        bank.set("x", soft, drive="guess")


def test_templates_of_the_same_gains_share_one_discretisation():
    """The expm is cached per gain vector and period (an env step commands gains the loop's templates reuse)."""
    from controllers.template import transition

    ImpedanceTemplate(NOMINAL, 0.001)
    hits, misses = transition.cache_info().hits, transition.cache_info().misses
    ImpedanceTemplate(NOMINAL.model_copy(), 0.001)  # equal gains: no second expm
    assert (transition.cache_info().hits, transition.cache_info().misses) == (hits + 1, misses)
    ImpedanceTemplate(NOMINAL, 0.0005)  # another period: a new one
    assert transition.cache_info().misses == misses + 1
