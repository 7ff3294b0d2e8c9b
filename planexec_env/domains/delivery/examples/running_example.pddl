; The running example of "Robust Execution of Deterministic Plans in
; Non-deterministic Environments", section 3: r0 at wp1 and r1 at wp0 meet at the
; machine m0, switch it on, load an order and deliver it to wp1.
(define (problem running_example)
  (:domain robot_delivery)
  (:objects
    r0 r1 - robot
    wp0 wp1 - waypoint
    m0 - machine)
  (:init
    (robot_at r0 wp1)
    (robot_at r1 wp0)
    (localised r0)
    (localised r1)
    (delivery_destination wp1)
    (= (distance wp0 wp1) 10)
    (= (distance wp1 wp0) 10)
    (= (distance wp0 m0) 9)
    (= (distance m0 wp0) 9)
    (= (distance wp1 m0) 14)
    (= (distance m0 wp1) 14)
    (= (battery r0) 1000)
    (= (battery r1) 1000)
    (= (battery_capacity r0) 1000)
    (= (battery_capacity r1) 1000)
    (= (energy_per_distance) 1))
  (:goal (order_delivered wp1))
  (:metric minimize (total-time)))
