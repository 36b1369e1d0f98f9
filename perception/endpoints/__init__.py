"""Finding where the cable ends in an image: the start points for tracing."""
from perception.endpoints.detect import Endpoint, detect_endpoints
from perception.endpoints.mask import cable_mask

__all__ = ["Endpoint", "cable_mask", "detect_endpoints"]
