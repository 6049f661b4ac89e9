"""What this process has cost so far (ROS-free): CPU time and peak memory, from
``getrusage(RUSAGE_SELF)``. Each node records its own at exit (the world in
summary.json, each agent in its stats file), so the figures survive any launcher."""
import resource


def process_usage():
    """{"cpu_s": user + system CPU seconds, "peak_rss_mib": largest resident set (ru_maxrss, KiB on Linux)}."""
    u = resource.getrusage(resource.RUSAGE_SELF)
    return {"cpu_s": round(u.ru_utime + u.ru_stime, 3), "peak_rss_mib": round(u.ru_maxrss / 1024, 1)}
