# One teaching event of a demonstration (/events).
# event: start, keyframe, segment_on, segment_off, release, end, discard or interrupted.
std_msgs/Header header
string event
# demo_type: keyframe, trajectory or hybrid; demo_index: the file's number in the session.
string demo_type
uint32 demo_index
# Keyframes and segments recorded so far in this demonstration.
uint32 keyframe_count
uint32 segment_count
# Index of the /joint_states sample this event marks.
int64 sample_index
string detail
