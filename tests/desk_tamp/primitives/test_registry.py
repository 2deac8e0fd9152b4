"""The registry: every PDDL action has a primitive, and each gets its own parameters."""

from __future__ import annotations

import dataclasses
import inspect

import pytest

from desk_tamp.errors import DeskTampError, InputError
from desk_tamp.primitives.contact_grasp import ContactGraspParams
from desk_tamp.primitives.paper_grasp import PaperGraspParams
from desk_tamp.primitives.pry_grasp import PryParams
from desk_tamp.primitives.registry import (
    DEFAULT_PRIMITIVE_PARAMS,
    PRIMITIVE_OF_ACTION,
    PrimitiveParams,
    params_for,
    primitive_for,
)
from desk_tamp.symbolic.pddl import desk_domain


def test_every_action_of_the_domain_has_a_registered_primitive():
    assert set(desk_domain().actions) == set(PRIMITIVE_OF_ACTION)


@pytest.mark.parametrize("action", sorted(PRIMITIVE_OF_ACTION))
def test_each_primitive_takes_the_params_the_registry_gives_it(action):
    function = primitive_for(action)
    default = inspect.signature(function).parameters["params"].default
    assert params_for(action) == default
    assert dataclasses.is_dataclass(default) and type(default).__dataclass_params__.frozen


def test_a_study_varies_one_field_and_leaves_the_rest():
    varied = dataclasses.replace(DEFAULT_PRIMITIVE_PARAMS, contact_grasp=dataclasses.replace(
        DEFAULT_PRIMITIVE_PARAMS.contact_grasp, grasp_depth_factor=0.5))
    assert params_for("contact-grasp", varied).grasp_depth_factor == 0.5
    assert params_for("contact-grasp").grasp_depth_factor == 1.5
    assert varied.pry == DEFAULT_PRIMITIVE_PARAMS.pry
    assert PrimitiveParams() == DEFAULT_PRIMITIVE_PARAMS


def test_unknown_action_names_the_known_ones():
    with pytest.raises(DeskTampError, match="known: contact-grasp"):
        primitive_for("juggle")


@pytest.mark.parametrize("make, field", [
    (lambda: ContactGraspParams(grasp_depth_factor=0.0), "grasp_depth_factor"),
    (lambda: PaperGraspParams(grasp_position_m=-0.01), "grasp_position_m"),
    (lambda: PryParams(prying_angle_rad=1.2), "prying_angle_rad"),
])
def test_bad_parameters_are_rejected_naming_the_field(make, field):
    with pytest.raises(InputError, match=field):
        make()
