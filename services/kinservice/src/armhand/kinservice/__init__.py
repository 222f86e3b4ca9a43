"""armhand.kinservice: the kinematics service. It serves `armhand.kinematics.queries` over
Zenoh (`armhand serve kin`); the library itself knows nothing of Zenoh."""
