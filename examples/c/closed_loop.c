/* The C runtime in a closed loop: a 3 kg box loaded off-centre onto the pitch axis of a level robot.
 *
 *     make example-c
 *
 * builds this file with design/runtime/c/gimbal.c and surfaces/pitch.h and runs it. The plant is the
 * pendulum theta'' = X1 sin(theta) + X2 cos(theta) + X3 (torque - damping alpha') with the motor's
 * torque lag, integrated in 0.1 ms steps (the robot level: alpha = theta). It prints the box's tilt
 * as it goes, the X the estimator found and the limits the robot's planner reads for that box. */
#include <math.h>
#include <stdio.h>

#include "gimbal.h"
#include "pitch.h"

#define DEG 57.29577951308232   /* degrees per radian */

int main(void)
{
    static gimbal_controller pitch;                             /* the controller's state: yours */
    const gimbal_schedule *s = &gimbal_schedule_pitch;
    const double x1 = -24.665522, x2 = -4.91428, x3 = 8.190008; /* Table 2's 3 kg offset box */
    const double dt = 0.001, h = dt / 10;
    double theta = 0.0, omega = 0.0, torque = 0.0, sag = 0.0;
    gimbal_real gains[3], ramp, steps;
    gimbal_inputs in = {GIMBAL_NOT_GIVEN, GIMBAL_NOT_GIVEN, GIMBAL_NOT_GIVEN, GIMBAL_NOT_GIVEN,
                        GIMBAL_NOT_GIVEN, GIMBAL_NOT_GIVEN, GIMBAL_NOT_GIVEN};
    int k, j;

    if (gimbal_controller_init(&pitch, s, (gimbal_real)dt) != 0) {
        fprintf(stderr, "the schedule or the sample time was refused\n");
        return 1;
    }
    in.theta = in.theta_dot = in.alpha_dot = in.alpha = 0;      /* switched on: the box empty, level, still */
    for (k = 0; k < 500; k++)
        gimbal_controller_step(&pitch, &in);
    for (k = 0; k < 3000; k++) {                                /* t = 0: the luggage goes in; 3 s at 1 kHz */
        gimbal_real command;
        in.theta = (gimbal_real)theta;                          /* the box IMU, rad and rad/s */
        in.theta_dot = (gimbal_real)omega;
        in.alpha = (gimbal_real)theta;                          /* the encoder: the robot is level */
        in.alpha_dot = (gimbal_real)omega;
        command = gimbal_controller_step(&pitch, &in);          /* N m */
        for (j = 0; j < 10; j++) {                              /* the plant, the command held (Euler) */
            torque += (command - torque) * h / s->plant.torque_lag;
            omega += h * (x1 * sin(theta) + x2 * cos(theta) + x3 * (torque - s->plant.damping * omega));
            theta += h * omega;
        }
        if (fabs(theta) > sag)
            sag = fabs(theta);
        if (k % 500 == 0)
            printf("t %3.1f s  box %+6.2f deg  torque %+.3f N m  X3 found %6.2f\n", k * dt, theta * DEG,
                   (double)command, (double)pitch.x_filtered[2]);
    }
    gimbal_gains(s, pitch.x_filtered[1], pitch.x_filtered[2], gains);
    printf("sag %.2f deg; X2 found %.2f (box %.2f), X3 %.2f (box %.2f); Kp, Ki, Kd = %.3g, %.3g, %.3g\n",
           sag * DEG, (double)pitch.x_filtered[1], x2, (double)pitch.x_filtered[2], x3,
           (double)gains[0], (double)gains[1], (double)gains[2]);
    if ((gimbal_motion_limit(s, pitch.x_filtered[1], pitch.x_filtered[2], &ramp) & GIMBAL_NO_SAFE_MOTION)
        || (gimbal_stair_limit(s, pitch.x_filtered[1], pitch.x_filtered[2], &steps) & GIMBAL_NO_SAFE_MOTION))
        printf("no safe motion for this box: the planner refuses it\n");
    else
        printf("the planner tilts this box over %.2f s or more and climbs at up to %.2f Hz\n", (double)ramp,
               (double)steps);
    return 0;
}
