"""The teaching side: the simulated world (pybullet), the virtual teacher, the
teaching daemon with its local control API, and MCAP recording and reading."""
