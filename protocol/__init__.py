"""The contract between processes: the push-action table, the shared PRNG, and (later)
the pydantic models, key expressions, codec and typed RPC."""
