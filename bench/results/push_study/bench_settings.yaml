solver: {bonmin_time_limit_s: 60.0}
