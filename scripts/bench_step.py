"""Benchmark: the cost of one evaluation of each system in Justin's simulated loop.

Prints one JSON line: microseconds per evaluation (best of --repeats batches), at
states near E1's rest state that change every call so no cache answers. A 1 kHz
simulation x times faster than real time leaves 1000 / x microseconds per step for
all of them together: the controller once per step, the platform, the admittance
and the plant at every integrator stage (two for RK2, about four for RK3).
``controller_plant_evaluations_us`` is the MultibodyPlant part of the controller's
step (pose, Jacobian, mass matrix, two bias terms, gravity).
``python_calc_overhead_us`` is what pydrake adds per Calc of a Python system inside
a simulation: from the plant simulated with one and with four trivial Python force
sources (RK2, 1 ms, 1 s), per extra Calc.

    python scripts/bench_step.py [--calls 200] [--repeats 10]
"""

import argparse
import json
import platform
import time

import numpy as np

from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import ResetIntegratorFromFlags, Simulator
from pydrake.systems.framework import DiagramBuilder, LeafSystem
from pydrake.systems.primitives import Adder

from wbimp_drake.loop.closed_loop import build_closed_loop
from wbimp_drake.robot.model import add_robot
from wbimp_drake.platforms.type12.systems import Type12VelocityController
from wbimp_drake.scenario.loading import load_scenario, shipped_scenario


def best_microseconds(evaluate, states, repeats):
    """Best over batches of the mean time of evaluate(state), in microseconds."""
    best = np.inf
    for _ in range(repeats):
        start = time.perf_counter()
        for state in states:
            evaluate(state)
        best = min(best, (time.perf_counter() - start) / len(states))
    return round(best * 1e6, 1)


class ZeroForce(LeafSystem):
    """Reads the plant state and outputs a zero force: the cheapest Python Calc."""

    def __init__(self, num_states, num_velocities):
        super().__init__()
        self._state = self.DeclareVectorInputPort("state", num_states)
        self._zeros = np.zeros(num_velocities)
        self.DeclareVectorOutputPort("force", num_velocities, self._calc)

    def _calc(self, context, output):
        self._state.Eval(context)
        output.SetFromVector(self._zeros)


def simulated_seconds(robot_config, num_sources, repeats):
    """Best wall time of 1 s of the plant alone with ``num_sources`` ZeroForce systems."""
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    add_robot(plant, robot_config)
    plant.Finalize()
    nv = plant.num_velocities()
    total = builder.AddSystem(Adder(num_sources, nv))
    for k in range(num_sources):
        source = builder.AddSystem(ZeroForce(plant.num_multibody_states(), nv))
        builder.Connect(plant.get_state_output_port(), source.get_input_port())
        builder.Connect(source.get_output_port(), total.get_input_port(k))
    builder.Connect(total.get_output_port(), plant.get_applied_generalized_force_input_port())
    diagram = builder.Build()
    best = np.inf
    for _ in range(repeats):
        simulator = Simulator(diagram)
        ResetIntegratorFromFlags(simulator, "runge_kutta2", 0.001).set_fixed_step_mode(True)
        simulator.Initialize()
        start = time.perf_counter()
        simulator.AdvanceTo(1.0)
        best = min(best, time.perf_counter() - start)
    return best


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--calls", type=int, default=200, help="evaluations per batch")
    parser.add_argument("--repeats", type=int, default=10, help="batches (best counts)")
    args = parser.parse_args()

    scenario = load_scenario(shipped_scenario("justin_e1.yaml"))
    loop = build_closed_loop(scenario)
    root = loop.create_context()
    x0 = loop.plant.GetPositionsAndVelocities(loop.plant.GetMyContextFromRoot(root))
    rng = np.random.default_rng(0)
    states = [x0 + 1e-3 * rng.standard_normal(x0.size) for _ in range(args.calls)]
    nr = loop.robot.num_base

    controller = loop.controller
    controller_context = controller.CreateDefaultContext()
    controller.get_rdd_des_input_port().FixValue(controller_context, np.zeros(nr))
    controller.get_m_adm_input_port().FixValue(controller_context, scenario.admittance.mass)
    controller.get_tcp_des_input_port().FixValue(controller_context, controller.default_tcp_des())

    def controller_step(x):
        controller.get_state_input_port().FixValue(controller_context, x)
        controller.get_tau_virt_output_port().Eval(controller_context)
        controller.get_tau_q_output_port().Eval(controller_context)

    ideal = loop.systems.platform.system
    ideal_context = ideal.CreateDefaultContext()
    for port, size in ((ideal.get_tau_q_input_port(), loop.robot.num_plant_upper),
                       (ideal.get_r_des_input_port(), nr), (ideal.get_rd_des_input_port(), nr),
                       (ideal.get_rdd_des_input_port(), nr)):
        port.FixValue(ideal_context, np.zeros(size))

    def platform_stage(x):
        ideal.get_state_input_port().FixValue(ideal_context, x)
        ideal.get_f_r_output_port().Eval(ideal_context)

    admittance = loop.admittance
    admittance_context = admittance.CreateDefaultContext()

    def admittance_stage(x):
        admittance.get_tau_virt_input_port().FixValue(admittance_context, x[:nr])
        admittance.EvalTimeDerivatives(admittance_context)

    law = Type12VelocityController(scenario.platform.type12)
    law_context = law.CreateDefaultContext()
    for port, size in ((law.get_r_des_input_port(), 3), (law.get_rd_des_input_port(), 3),
                       (law.get_steering_angles_input_port(),
                        scenario.platform.type12.geometry.num_wheels)):
        port.FixValue(law_context, np.zeros(size))
    law.get_base_state_input_port().FixValue(law_context, np.zeros(6))

    def law_stage(x):
        law.get_rdd_des_input_port().FixValue(law_context, x[:3])
        law.EvalTimeDerivatives(law_context)

    model_plant = controller._plant  # the controller's own copy, as it evaluates it
    model_context = model_plant.CreateDefaultContext()
    tcp = model_plant.GetFrameByName(loop.robot.tcp_frame)
    world = model_plant.world_frame()
    npos = loop.robot.num_positions

    def controller_plant_evaluations(x):
        model_plant.SetPositionsAndVelocities(model_context, x)
        tcp.CalcPoseInWorld(model_context)
        model_plant.CalcJacobianSpatialVelocity(
            model_context, JacobianWrtVariable.kV, tcp, np.zeros(3), world, world)
        model_plant.CalcMassMatrix(model_context)
        model_plant.CalcBiasTerm(model_context)
        v_without_base = x[npos:].copy()
        v_without_base[:nr] = 0.0
        model_plant.SetVelocities(model_context, v_without_base)
        model_plant.CalcBiasTerm(model_context)
        model_plant.CalcGravityGeneralizedForces(model_context)

    plant = loop.plant
    plant_context = plant.CreateDefaultContext()
    plant.get_applied_generalized_force_input_port().FixValue(
        plant_context, np.zeros(plant.num_velocities()))

    def plant_stage(x):
        plant.SetPositionsAndVelocities(plant_context, x)
        plant.EvalTimeDerivatives(plant_context)

    cases = {
        "impedance_controller_us": controller_step,
        "controller_plant_evaluations_us": controller_plant_evaluations,
        "ideal_platform_us": platform_stage,
        "admittance_us": admittance_stage,
        "type12_velocity_law_us": law_stage,
        "plant_dynamics_us": plant_stage,
    }
    result = {"machine": platform.processor() or platform.machine(), "calls": args.calls}
    for name, evaluate in cases.items():
        result[name] = best_microseconds(evaluate, states, args.repeats)
    # 1 s at 1 ms, two stages a step: 2000 Calcs per source.
    extra = simulated_seconds(scenario.robot, 4, args.repeats) - simulated_seconds(
        scenario.robot, 1, args.repeats)
    result["python_calc_overhead_us"] = round(extra / (3 * 2000) * 1e6, 1)
    print(json.dumps(result))


if __name__ == "__main__":
    main()
