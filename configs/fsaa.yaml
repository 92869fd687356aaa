# PROVISIONAL: the FSAA's own performance (seed Table 1) is unreadable in the OCR of the
# report. The one sourced number is the +-40 ft of lateral travel (seed section 2). The seed
# also says that only systems within the FSAA's capability can be emulated, so FSAA position
# and velocity limits are at least seed Table 2's. The other numbers below are the project's
# provisional reading (docs/physics.md §5), not the report's; replace them when a legible Table 1
# is found.
name: fsaa-provisional
description: FSAA per-axis limits, PROVISIONAL (seed Table 1 unreadable; only +-40 ft sway sourced)
provisional: true
length_unit: ft
limits:
  # order: surge x, sway y, heave z [ft, ft/s, ft/s²], roll, pitch, yaw [rad, rad/s, rad/s²]
  position: [4.0, 40.0, 4.0, 0.6, 0.6, 0.6]        # [1.2192, 12.192, 1.2192] m
  velocity: [4.0, 16.0, 4.0, 0.5, 0.5, 0.5]        # [1.2192, 4.8768, 1.2192] m/s
  acceleration: [10.0, 16.0, 10.0, 1.0, 1.0, 1.0]  # [3.048, 4.8768, 3.048] m/s²
