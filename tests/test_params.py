import math

import pytest

from taichipile.params import GrainModel, Growth, Params, Relaxation


def test_defaults_are_the_papers():
    p = Params()
    m = p.model
    assert (m.radius_small, m.radius_large, m.mass_small, m.mass_large) == (1.0, 1.4, 1.0, 1.96)
    assert (m.k_n, m.k_t, m.g, m.retention) == (0.1, 0.05, 0.001, 0.8)
    assert m.mu_f == 2 * m.mu and m.kt_f == 2 * m.k_t and m.kn_f == m.k_n
    assert p.growth.noise == 0.1 and p.relax.tol == 1e-4


def test_json_round_trip():
    p = Params.from_kwargs(n=123, mu=0.3, mu_floor=0.9, solver="cg", seed=7, floor="rolling")
    q = Params.from_json(p.to_json())
    assert q == p and q.model.mu_f == 0.9


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"k_n": -1.0}, "k_n"),
        ({"k_n": math.nan}, "k_n"),
        ({"k_t": math.inf}, "k_t"),
        ({"mu": -0.1}, "mu"),
        ({"n": 0}, "n"),
        ({"retention": 1.5}, "retention"),
        ({"retention": -0.01}, "retention"),
        ({"g": 0.0}, "g"),
        ({"tol": 0.0}, "tol"),
        ({"noise": -1.0}, "noise"),
        ({"slip_rule": "keep"}, "slip_rule"),
        ({"floor": "sticky"}, "floor"),
        ({"solver": "newton"}, "solver"),
        ({"n": 2.5}, "n"),
        ({"mu_floor": -1.0}, "mu_floor"),
    ],
)
def test_bad_values_name_parameter_and_range(kwargs, name):
    with pytest.raises(ValueError) as e:
        Params.from_kwargs(**kwargs)
    msg = str(e.value)
    assert msg.startswith(f"{name}=")
    assert "allowed" in msg or "integer" in msg


def test_unknown_parameter():
    with pytest.raises(ValueError, match="unknown parameter 'frobnicate'"):
        Params.from_kwargs(frobnicate=1)


def test_groups_are_frozen():
    with pytest.raises(AttributeError):
        GrainModel().mu = 2.0  # type: ignore[misc]
    assert Growth(n=5).n == 5 and Relaxation(solver="cg").solver == "cg"


def test_json_with_unknown_field_is_a_clear_error():
    import json

    data = json.loads(Params().to_json())
    data["relax"]["warp_factor"] = 9
    with pytest.raises(ValueError, match="warp_factor"):
        Params.from_json(json.dumps(data))
