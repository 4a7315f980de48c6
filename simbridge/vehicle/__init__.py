"""The simulated vehicle: the quadrotor rigid body and its position controllers."""
