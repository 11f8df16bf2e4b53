# r2d-train (offline fitting on the ground station) is built here once the
# GP engine exists; see the open trainer issue. Nothing is built yet.
