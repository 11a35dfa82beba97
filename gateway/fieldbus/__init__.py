"""A configured machine on its bus: the codec of its nodes and the bus load of its cycle."""
