# navsat parameters of the experiments' GNSS stage (`vinenav gnss --params`): keep RTK fixed
# solutions only. Float and single fixes under the canopy carry metre-level errors that are
# correlated over tens of seconds, which a filter cannot average away; the thesis, too, drove on
# RTK fix. Without this file every fix is published with its receiver covariance.
rejected_qualities: [1, 2, 5]
# The antenna's lever arm is removed with the IMU's orientation, whose own uncertainty is added to
# each fix's covariance (lever_arm_covariance: true, the default; false gives navsat_transform's).
