"""Analysis of recorded runs: odometry, replay of duties, ball discs, leader paths, re-enactment."""
