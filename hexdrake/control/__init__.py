"""The controller: the movement generator's settings and starting stance (movement), Algorithms 1-2 stage by stage,
compiled (stages), the legs' forward and inverse kinematics in them (kinematics_kernels), their LeafSystem
(generator), Algorithm 4's tripod gait (tripod), the learned networks of Eq. 2.22-2.24 (networks) with their
forward passes (network_kernels) and observations (observation_kernels) compiled, the six policies that combine
them (policies), the switcher that feeds them one trained policy's parameters per terrain (switcher), and the
course following that steers a long walk along a course (steering)."""
