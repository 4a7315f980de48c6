"""The companion's adapters to the outside: vehicle links (pymavlink, MAVSDK) and cameras."""
