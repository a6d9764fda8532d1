# The plant's end-of-run record: what it published, so that a reader of a recording
# can tell whether the recording holds the run to its end.  Published once, latched
# (reliable, transient-local), when the plant ends: its duration reached or a clean stop.
# header.stamp: the plant time of the plant's last step; header.frame_id: the run id.
std_msgs/Header header

# CylinderState messages with distinct stamps published on /pneu/a/state and
# /pneu/b/state (state 0, republished at start-up until answered, counts once).
uint64 states_a
uint64 states_b

# Plant steps integrated whose states were not published (real-time overruns): a gap
# the plant left, not a loss of the recording.
uint64 unpublished_states

# The control period [s]: the spacing of the published states.
float64 period

# header.stamp of the last state published on each axis (zero when none was).
builtin_interfaces/Time last_state_a
builtin_interfaces/Time last_state_b

# How the run ended.
uint8 ENDED_DURATION=1
uint8 ENDED_STOPPED=2
uint8 ended
