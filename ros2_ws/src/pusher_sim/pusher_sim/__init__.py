"""pusher_sim."""
