"""What is proven in closed loop: simulation, Table 1 and 2, validation, Monte Carlo, coupled gimbal, sign-off."""
