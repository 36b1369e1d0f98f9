"""Seeing the cable: tracing, crossings and over/under, knot topology, grasp points, endpoints."""
