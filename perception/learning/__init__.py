"""Learning side of perception: synthetic data, the tracer network and the over/under classifier."""
