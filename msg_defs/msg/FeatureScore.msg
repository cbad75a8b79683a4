# Relevance of one feature across the demonstrations of a task (DTW + weighted correlation).
string name
float64 correlation                # mean pairwise Pearson correlation of DTW-aligned signals
float64 dtw_distance               # mean pairwise DTW distance, normalized to [0, 1] across features
float64 weighted_score             # correlation weighted by the DTW distance
float64 p_value                    # largest (worst) pairwise Pearson p-value
bool constant                      # the feature never changes in any demonstration
bool selected                      # part of the current selection
