"""The simulation: world, physics, supply, the leader, the onboard camera and its lens (MuJoCo)."""
