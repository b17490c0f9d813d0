"""The type (1,2) wheeled platform: config, kinematics, the feedback-linearizing velocity
law, its systems and the builder that wires them (the platform kind ``type12``)."""
