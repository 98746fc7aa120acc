"""The roll-out room: where policies drive episodes.

- :mod:`.decision`: the :class:`Decision` every policy returns each step, and the contract
  the loop holds it to (read it first);
- :mod:`.episode`: the episode loop, one seed on one backend, optionally recorded to MCAP;
- :mod:`.runner`: many seeds, serially or spread over workers, records back in seed order;
- :mod:`.collection`: the recording loop, chunks of seeds into MCAP part files with the
  driving policy's :class:`Tally`.

Nothing is imported here: policies import :mod:`.decision`, and the loop imports policies.
"""
