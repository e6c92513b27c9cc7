"""GPD detection core (transport-free): candidates, grasp images and, later, the classifier."""
