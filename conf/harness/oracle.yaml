# Follows the geodesic shortest path (one primitive per decision) and stops within 0.5 m of the goal.
name: oracle
