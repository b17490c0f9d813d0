"""What the robot touches: a wall or a table as a linearizable contact, and the base's rest state in contact."""
