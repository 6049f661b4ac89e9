"""uav_search_tools: start, watch, record, plot and benchmark uav-search missions."""
