"""The whole cell on one machine: `armhand up` and `armhand demo`, and the supervisor that
starts each service as its own process and keeps them until stopped."""
