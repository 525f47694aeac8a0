# SCDQEM score of a whole dataset (all pairs of all bags of one run).
std_msgs/Header header
string detector            # surf | sift | akaze | orb
float64 h_threshold        # px, H
uint32 pairs               # pairs scored
uint32 pairs_with_matches  # pairs with at least one kept match (enter DCB/SDC)
float64 mean_avdisc        # px, signed mean of the per-pair AVDISC
float64 std_avdisc         # px, population standard deviation of the per-pair AVDISC
float64 dcb                # 1 / (1 + |mean_avdisc|)
float64 sdc                # 1 / (1 + std_avdisc)
bool has_ground_truth      # at least one pair had ground truth
float64 poa                # mean POA_e over pairs with ground truth; NaN if none
float64 cpl                # mean CPL_e over pairs with ground truth; NaN if none
ScdqemPairScore[] pair_scores
