"""State estimation: sensor models, filters for ground robots and the quadrotor, consistency checks."""
