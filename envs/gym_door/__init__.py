"""MuJoCo door-opening environment: a Franka Panda or a UR5e pulls a hinged door open by its handle."""

from gymnasium.envs.registration import register

register(
    id="gym_door/OpenDoor-v0",
    entry_point="gym_door.env:DoorEnv",
    max_episode_steps=180,
    nondeterministic=False,
)
