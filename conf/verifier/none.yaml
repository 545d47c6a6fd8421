# No verification: the goal advances when the executor claims it.
name: none
