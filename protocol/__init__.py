"""The contract between processes: the push-action table, the pydantic wire models and their
codec, the key expressions, and the thesis's two remote interfaces. It imports neither Zenoh,
numba nor mcap, so any program can speak the protocol."""
