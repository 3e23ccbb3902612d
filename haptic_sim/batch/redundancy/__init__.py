"""The offline redundancy study of thesis ch. 4 (§4.7-4.8): the nine methods of
controllers/redundancy_methods.py on the prescribed end-effector trajectories, the joint
motion, the ch. 5 motor torques and the comparison's indices, one row per method and
trajectory (``trajectories``, ``study``, ``indices``, ``rows``)."""
