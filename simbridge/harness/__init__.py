"""The one place simbridge meets the companion: the companion core as a lockstep pilot
(:mod:`.companion_pilot`) and the missions it flies, recorded as flight logs (:mod:`.flights`)."""
