"""The contract between processes: the push-action table, shared geometry and PRNG, the
pydantic wire models, codec, key expressions, the RMI interface tables and typed RPC."""
