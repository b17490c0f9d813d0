# Fig. 4 of Dietrich et al. (2016) at four TCP stiffnesses: the 3-DOF linear robot's
# pole maps over (m_adm, d_adm), with and without compensation, for K = 0.5, 1, 2 and
# 5 N/m (the fig4_linear3dof preset's 81 x 81 grid), into one resumable HDF5 file.
#   wbimp sweep diagrams/sweep_linear3dof_stiffness.yaml --out out/sweep_stiffness.h5
description: "3-DOF linear robot: pole maps for K = 0.5, 1, 2, 5 N/m"
model: linear3dof
variants:
  - ["impedance.stiffness=[0.5]"]
  - ["impedance.stiffness=[1.0]"]
  - ["impedance.stiffness=[2.0]"]
  - ["impedance.stiffness=[5.0]"]
labels: [K_0.5, K_1, K_2, K_5]
