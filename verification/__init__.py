"""Standard scenes, analytic references, convergence and speed-accuracy studies."""
