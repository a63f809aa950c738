# One result of a ratemd daemon (proto/ratem.proto, message Result), as
# ratem-ros publishes it: what the modality recognised at one of its local
# events, and what it predicts next. README, "Bring your own sensor: ROS".

# stamp: the event's time (see ratem-ros --stamp): the scan's header.stamp
# when the daemon dates inputs by their own time (input.use_sample_time =
# true), else the daemon's wall clock at the event. frame_id: ratem-ros
# --fixed-frame, or "ratem" without one.
std_msgs/Header header

string modality        # the daemon's modality (node.name)
uint64 instance        # the daemon's start: a new value after a restart
uint64 sequence        # +1 per result of that instance: a gap is a lost result
uint64 map_id          # the daemon's map: receptor ids mean something only within it

int64 event            # the local event: the clustering's cell (a place under scan_match)
uint64 receptor        # the winner receptor of the temporal map
float64 activity       # its activity, [0, 1]
bool recognised        # an existing receptor reached alpha_high: a known sequence
float64 t_s            # the event's time on the daemon's clock (the sample's own with use_sample_time)
float64 wall_time_s    # the daemon's wall clock (Unix epoch, s) when it handled the sample
float64 h              # H over the last node.h_window local events

# The standing prediction (all zero when predicted is false).
bool predicted
uint64 predicted_receptor
int64 predicted_event
float64 predicted_t_s          # when the predicted event is expected, on the clock of t_s
float64 predicted_tolerance_s  # the predicting edge's tolerance
float64 confidence             # [0, 1]: the chance, as the map's record has it, that it comes true
uint8 prediction_source        # one of the PREDICTION_* values below
uint8 PREDICTION_NONE = 0      # no prediction stands
uint8 PREDICTION_WINNER = 1    # an output edge of the winner
uint8 PREDICTION_FRONT = 2     # an output edge of another receptor of the wave front
uint8 PREDICTION_SIBLING = 3   # the winner names nothing: another receptor of its event
uint8 PREDICTION_CARRIED = 4   # nothing names a successor: an earlier prediction, still in time

# The next event as the map forecasts it; has_forecast false: none.
bool has_forecast
int64 forecast_event

# clustering.features = "scan_match": where the sample lies relative to the
# keyframe of the place it recognised (metres, radians, counter-clockwise),
# and the share of its points within 0.1 m of the keyframe's; has_alignment
# false: another front end.
bool has_alignment
float64 dx_m
float64 dy_m
float64 dtheta_rad
float64 match_quality
