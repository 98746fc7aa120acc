"""The roll-out room: where policies drive episodes.

- :mod:`.decision`: the :class:`Decision` every policy returns each step, and the contract
  the loop holds it to (read it first);
- :mod:`.episode`: the episode loop, one seed on one backend, optionally recorded to MCAP;
- :mod:`.chunk`: a chunk of seeds driven by one policy on one backend, the unit every
  executor runs, with the policy's :class:`Tally` and, from a remote worker, its log's bytes;
- :mod:`.executors` and :mod:`.ray_actors`: where chunks run (this process, a process pool,
  Ray actors), behind one interface;
- :mod:`.runner`: many seeds, records back in seed order;
- :mod:`.collection`: the recording loop, one MCAP part file per worker.

Nothing is imported here: policies import :mod:`.decision`, and the loop imports policies.
"""
