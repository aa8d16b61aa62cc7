"""The runtime under the contract: request/reply, publish/subscribe and liveliness over raw
bytes (`transport.base`), in one process (`transport.inprocess`) or over Zenoh
(`transport.zenoh_session`); typed RPC on top (`transport.rpc`); and what every process of the
system runs with: admission and resource limits, injected faults, TLS and access rules, RPC
traces, periodic ticks, stop signals, recordings and atomic files."""
