# The features chosen for segmentation and learning.
std_msgs/Header header
string task
string method                      # "threshold" (the paper's T x best) or "permutation" (FDR)
float64 threshold                  # T for "threshold", FDR level q for "permutation"
string[] features                  # selected feature names, best first
FeatureScore[] scores              # every scored feature, best first
