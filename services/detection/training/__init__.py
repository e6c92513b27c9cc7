"""Training data and the classifier's training: objects, views, labels, dataset, LeNet runs."""
