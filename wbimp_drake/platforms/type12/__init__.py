"""The type (1,2) wheeled platform: kinematics, feedback-linearizing velocity law, wheel loops."""
