"""Medians and percentiles of measured figures (ROS-free), as the summaries give them."""


def median(values):
    v = sorted(values)
    return v[len(v) // 2]


def p99(values):
    v = sorted(values)
    return v[int(0.99 * (len(v) - 1))]


def figures_ms(values):
    """{"median", "p99", "count"} of latencies in ms, rounded; {} when there are none."""
    if not values:
        return {}
    return {"median": round(median(values), 3), "p99": round(p99(values), 3), "count": len(values)}
