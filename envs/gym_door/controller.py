"""End-effector pose -> joint position targets by differential IK (mink), and gripper width -> ctrl.

The IK runs on a separate arm-only model whose configuration is integrated from the previous solution
(not reset to the measured joints each step), so contact forces that make the arm lag do not feed
back into the targets; the solution is sent to the arm's position servos.
"""

from collections.abc import Mapping

import mink
import mujoco
import numpy as np

from gym_door import constants as c

# Reachable end-effector positions [m] in the base frame; targets outside are clamped onto this box.
WORKSPACE_LOW = np.array([0.0, -0.7, 0.03])
WORKSPACE_HIGH = np.array([0.95, 0.7, 1.0])
# A target not reached by the IK solution within these tolerances counts as clamped (unreachable).
POSITION_TOLERANCE = 0.02  # [m]
ORIENTATION_TOLERANCE = 0.2  # [rad]
SETTLE_DT = 0.05  # [s] integration step of `ArmController.settle` (no velocity limit at reset)


class ArmController:
    """Differential IK on the `pinch` site with posture regularisation, joint and velocity limits.

    Args:
        arm_model: arm-only model from `gym_door.scene.build_arm_model` (nq = the arm's joints).
        max_velocity: speed limit of every joint of `arm_model`, by name [rad/s].
        control_dt: control period [s]; the joint velocity limits bound the motion within it.
        iterations: IK iterations per control step (each integrates control_dt / iterations).
    """

    def __init__(
        self,
        arm_model: mujoco.MjModel,
        max_velocity: Mapping[str, float],
        control_dt: float,
        iterations: int = 2,
    ):
        self._configuration = mink.Configuration(arm_model)
        self._frame_task = mink.FrameTask(
            frame_name=c.EE_SITE, frame_type="site", position_cost=1.0, orientation_cost=0.5, lm_damping=1e-3
        )
        self._posture_task = mink.PostureTask(arm_model, cost=1e-2)
        # A weak pull towards q_start in `settle`: it picks the redundant solution near home without
        # biasing the converged pose (as the control posture cost does by ~1 mm).
        self._settle_posture_task = mink.PostureTask(arm_model, cost=1e-5)
        self._limits = [mink.ConfigurationLimit(arm_model), mink.VelocityLimit(arm_model, dict(max_velocity))]
        self._dt = control_dt / iterations
        self._iterations = iterations

    def reset(self, q: np.ndarray, posture: np.ndarray | None = None) -> None:
        """Start from the arm joint positions q (nq,) [rad]; `posture` (default: q) is the posture target."""
        self._configuration.update(np.asarray(q, dtype=np.float64).copy())
        self._posture_task.set_target(self._configuration.q if posture is None else np.asarray(posture))

    def settle(
        self, position: np.ndarray, rotation: np.ndarray, q_start: np.ndarray, max_iterations: int = 300
    ) -> np.ndarray:
        """Joint positions (nq,) [rad] that put `pinch` at the pose, by IK iterated from `q_start` to
        convergence (for a start pose at reset; the posture target stays `q_start`).

        Raises:
            ValueError: when the pose is not reached within the tolerances (unreachable start pose).
        """
        self.reset(q_start)
        self._settle_posture_task.set_target(self._configuration.q)
        target = mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(rotation), position)
        self._frame_task.set_target(target)
        tasks, limits = [self._frame_task, self._settle_posture_task], self._limits[:1]
        for _ in range(max_iterations):
            velocity = mink.solve_ik(self._configuration, tasks, SETTLE_DT, "daqp", 1e-3, limits=limits)
            self._configuration.integrate_inplace(velocity, SETTLE_DT)
            if np.linalg.norm(velocity) * SETTLE_DT < 1e-6:
                break
        reached_pos, reached_rot = self.pose()
        angle_error = np.arccos(np.clip((np.trace(reached_rot.T @ rotation) - 1) / 2, -1.0, 1.0))
        if np.linalg.norm(reached_pos - position) > 1e-3 or angle_error > 1e-2:
            raise ValueError(
                f"start pose {np.round(position, 3).tolist()} is not reachable "
                f"(IK stops {np.linalg.norm(reached_pos - position):.3f} m, {np.rad2deg(angle_error):.1f} deg away)."
            )
        return self._configuration.q.copy()

    def pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Pose of the `pinch` site at the current IK solution: position (3,) [m], rotation (3, 3)."""
        transform = self._configuration.get_transform_frame_to_world(c.EE_SITE, "site")
        return transform.translation(), transform.rotation().as_matrix()

    def solve(self, position: np.ndarray, rotation: np.ndarray) -> tuple[np.ndarray, bool]:
        """Move the IK solution towards the target pose (base frame) for one control step.

        Returns:
            q: (nq,) joint position targets [rad].
            clamped: the target lay outside the workspace box or was not reached within tolerance.
        """
        clipped = np.clip(position, WORKSPACE_LOW, WORKSPACE_HIGH)
        clamped = not np.allclose(clipped, position)
        target = mink.SE3.from_rotation_and_translation(mink.SO3.from_matrix(rotation), clipped)
        self._frame_task.set_target(target)
        tasks = [self._frame_task, self._posture_task]
        for _ in range(self._iterations):
            try:
                velocity = mink.solve_ik(
                    self._configuration, tasks, self._dt, "daqp", 1e-3, limits=self._limits
                )
            except mink.NoSolutionFound:
                return self._configuration.q.copy(), True
            self._configuration.integrate_inplace(velocity, self._dt)
        reached_pos, reached_rot = self.pose()
        angle_error = np.arccos(np.clip((np.trace(reached_rot.T @ rotation) - 1) / 2, -1.0, 1.0))
        clamped |= bool(np.linalg.norm(reached_pos - clipped) > POSITION_TOLERANCE)
        clamped |= bool(angle_error > ORIENTATION_TOLERANCE)
        return self._configuration.q.copy(), clamped


def gripper_ctrl(width: float) -> float:
    """Commanded opening [m] (0 closed .. 0.085 open) -> `fingers_actuator` ctrl (0 = open .. 255)."""
    width = float(np.clip(width, 0.0, c.GRIPPER_MAX_WIDTH))
    return c.GRIPPER_CTRL_MAX * (1.0 - width / c.GRIPPER_MAX_WIDTH)
