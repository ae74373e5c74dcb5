# Beans in the spoon and in the cup (/beans), and their mass in grams.
std_msgs/Header header
uint32 beans_in_spoon
uint32 beans_in_cup
float64 grams_in_spoon
float64 grams_in_cup
