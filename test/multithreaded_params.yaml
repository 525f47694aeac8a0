# nodelet_soak_multithreaded.test: the input callbacks on the nodelet manager's worker threads.
multithreaded_callbacks: true
