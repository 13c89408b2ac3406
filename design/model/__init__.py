"""The plant and what the design simulates: one axis, its loop, the design scenario, the coupled gimbal."""
