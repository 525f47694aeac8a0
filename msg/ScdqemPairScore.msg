# SCDQEM score of one stereo pair (paper 001, section 3).
# header.stamp is the left image's stamp.
std_msgs/Header header
string bag                 # bag the pair came from
uint32 index               # 0-based pair index within the run
uint32 keypoints_left
uint32 keypoints_right
uint32 matches             # best-match pairs (L2 or Hamming)
uint32 matches_kept        # matches with |y_left - y_right| <= H
float64 avdisc             # px, mean of (y_left - y_right) over kept matches; NaN if none kept
bool has_ground_truth
float64 poa                # POA_e in [0, 1]; NaN without ground truth
float64 cpl                # CPL_e in [0, 1]; NaN without ground truth
uint32 occluded_pixels     # |C|, pixels flagged by Eq. 4 (+ mask)
