# indoor, with a cloud already at the 2.5 cm grid kept whole (no second sampling; the fpfh-sc2
# baseline's voxel rule), for RIGA and its FPFH second pose alike
base: indoor
sampling: {resample: auto}
